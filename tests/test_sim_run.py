"""The simulation driver: removal, lineage, determinism, restart, output, CLI, bad input."""

from __future__ import annotations

import numba
import numpy as np
import pytest
import yaml

from microdomains.cli import main
from microdomains.sim import Params, SimulationInterrupted, simulate
from microdomains.trajectory import AGENT_VARS, open_trajectory

SMALL = Params(P=1.0, a_d=4.0, domain=12.0, seed=4)  # the default E and integrator (rkc1)
T_END = 5.0  # the D = 12 disk fills at t ~ 4: removals happen
EVERY = 0.25


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "small.nc"
    ds = simulate(SMALL, T_END, snapshot_every=EVERY, out=out)
    return out, ds


def frames(ds):
    offs = np.concatenate([[0], np.cumsum(ds["count"].values)])
    for i, t in enumerate(ds["time"].values):
        yield float(t), {k: ds[k].values[offs[i]:offs[i + 1]] for k in AGENT_VARS}


def test_output_is_a_valid_trajectory_with_provenance(small_run):
    out, ds = small_run
    traj = open_trajectory(out)
    np.testing.assert_allclose(traj.time, np.arange(0, T_END + 1e-9, EVERY))
    for key in ("P", "a_d", "domain", "E", "seed", "sigma_g", "sigma_theta", "kappa",
                "integrator", "dt", "width", "code_version", "integrator_steps",
                "wall_time_s", "n_divisions", "n_removals", "max_overlap"):
        assert key in traj.attrs, key
    assert traj.attrs["integrator"] == "rkc1" and traj.attrs["seed"] == SMALL.seed
    assert traj.attrs["n_removals"] > 0  # the disk filled
    assert traj.frame(-1)["overlap"].max() > 0
    assert not out.with_name(out.name + ".ckpt").exists()


def test_no_agent_centre_beyond_half_domain_in_any_snapshot(small_run):
    _, ds = small_run
    r = np.hypot(ds["x"].values, ds["y"].values)
    assert r.max() < SMALL.domain / 2
    assert np.all(np.isfinite(r))


def test_lineage_parents_exist_earlier_and_ids_unique(small_run):
    _, ds = small_run
    seen: dict[int, tuple[int, float]] = {}
    for i, (t, f) in enumerate(frames(ds)):
        ids = f["id"].tolist()
        assert len(set(ids)) == len(ids)
        assert np.all(np.diff(f["id"]) > 0)  # canonical order
        for a, par, b in zip(ids, f["parent_id"].tolist(), f["birth_time"].tolist(),
                             strict=True):
            if a in seen:
                assert seen[a] == (par, b)  # lineage never changes
                continue
            if i == 0:
                assert par == -1 and a == 0
            else:
                assert par in seen, f"parent {par} of {a} never seen before t={t}"
                assert seen[par][1] < b <= t + 1e-6
            seen[a] = (par, b)


def test_same_seed_gives_identical_data(small_run):
    _, ref = small_run
    ds = simulate(SMALL, T_END, snapshot_every=EVERY)
    for k in ("time", "count", *AGENT_VARS):
        assert np.array_equal(ds[k].values, ref[k].values), k
    other = simulate(SMALL.replace(seed=5), 1.5, snapshot_every=EVERY)
    assert not np.array_equal(other["theta"].values[:1], ref["theta"].values[:1])


def test_identical_data_for_one_and_two_threads(monkeypatch):
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    from microdomains.sim import system

    monkeypatch.setattr(system, "PARALLEL_MIN_AGENTS", 0)  # parallel kernels at any N
    # soft contacts, large steps: few parallel regions (their launch is slow on a busy host)
    p = SMALL.replace(E=100.0, dt=1e-3, domain=10.0)
    before = numba.get_num_threads()
    try:
        runs = []
        for threads in (1, 2):
            runs.append(simulate(p, 4.5, snapshot_every=0.5, threads=threads))
    finally:
        numba.set_num_threads(before)
    assert runs[1].attrs["n_removals"] > 0 and runs[1].attrs["threads"] == 2
    for k in ("time", "count", *AGENT_VARS):
        assert np.array_equal(runs[0][k].values, runs[1][k].values), k


def test_interrupted_run_resumes_bit_identically(small_run, tmp_path):
    _, ref = small_run
    out = tmp_path / "resumed.nc"
    ckpt = tmp_path / "resumed.nc.ckpt"
    with pytest.raises(SimulationInterrupted):
        simulate(SMALL, T_END, snapshot_every=EVERY, out=out, checkpoint_minutes=1e-9,
                 stop_after_checkpoints=6)
    assert ckpt.exists() and not out.exists()
    with pytest.raises(SimulationInterrupted):  # a second interruption, from the checkpoint
        simulate(SMALL, T_END, snapshot_every=EVERY, out=out, checkpoint_minutes=1e-9,
                 stop_after_checkpoints=5)
    ds = simulate(SMALL, T_END, snapshot_every=EVERY, out=out)
    assert not ckpt.exists() and out.exists()
    for k in ("time", "count", *AGENT_VARS):
        assert np.array_equal(ds[k].values, ref[k].values), k
    assert ds.attrs["n_resumes"] == 2
    for k in ("integrator_steps", "n_divisions", "n_removals", "neighbour_builds", "rhs_calls",
              "integrator_max_step_displacement"):
        assert ds.attrs[k] == ref.attrs[k], k


def test_code_version_is_taken_at_start_and_a_resume_records_the_earlier_one(tmp_path,
                                                                             monkeypatch):
    """A commit during a long run must not relabel it: the version is the one the process
    started with; a run resumed from another version's checkpoint says so."""
    import microdomains.sim.run as run_mod

    versions = iter(["v-start", "v-later"] + ["v-later"] * 1000)
    monkeypatch.setattr(run_mod, "code_version", lambda: next(versions))
    p = SMALL.replace(domain=8.0)
    ds = simulate(p, 1.5)
    assert ds.attrs["code_version"] == "v-start"
    assert "earlier_code_versions" not in ds.attrs
    versions = iter(["v-old"] + ["v-new"] * 1000)
    out = tmp_path / "v.nc"
    with pytest.raises(SimulationInterrupted):
        simulate(p, 1.5, out=out, checkpoint_minutes=1e-9, stop_after_checkpoints=1)
    ds = simulate(p, 1.5, out=out)
    assert ds.attrs["code_version"] == "v-new"
    assert ds.attrs["earlier_code_versions"] == "v-old"


def test_checkpoint_of_other_parameters_is_refused(tmp_path):
    out = tmp_path / "x.nc"
    p = SMALL.replace(domain=8.0)
    with pytest.raises(SimulationInterrupted):
        simulate(p, 2.0, out=out, checkpoint_minutes=1e-9, stop_after_checkpoints=1)
    with pytest.raises(ValueError, match=r"different parameters \(E: checkpoint 180000.0"):
        simulate(p.replace(E=2e4), 2.0, out=out)
    with pytest.raises(ValueError, match="snapshot_every"):
        simulate(p, 2.0, snapshot_every=0.25, out=out)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"P": 2.5}, r"P=2.5 is out of range: allowed P in \[0, 2\]"),
    ({"P": -0.1}, r"P=-0.1 is out of range"),
    ({"a_d": 1.5}, r"a_d=1.5 is out of range: allowed a_d >= 2"),
    ({"domain": 0.0}, r"domain=0.0 is out of range: allowed domain > 0"),
    ({"E": -1.0}, r"E=-1.0 is out of range"),
    ({"dt": 0.0}, r"dt=0.0 is out of range: allowed dt > 0"),
    ({"sigma_g": 1.0}, r"sigma_g=1.0 is out of range: allowed sigma_g in \[0, 1\)"),
    ({"kappa": 0.0}, r"kappa=0.0 is out of range"),
    ({"seed": -3}, r"seed=-3 is out of range: allowed integer >= 0"),
    ({"integrator": "rk4"}, r"integrator=.rk4. is unknown: allowed euler, heun"),
    ({"contact": "three_point"},
     r"contact=.three_point. is unknown: allowed manifold, single_point"),
    ({"P": float("nan")}, r"P=nan must be finite"),
])
def test_bad_parameters_raise_naming_key_value_and_range(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Params(**kwargs)


def test_params_defaults_are_the_schema_defaults():
    from dataclasses import fields

    from microdomains.sim.params import _CONFIG_KEYS
    from microdomains.workflow import load_schema

    props = load_schema()["properties"]
    defaults = {f.name: f.default for f in fields(Params)}
    for (section, key), field in _CONFIG_KEYS.items():
        assert props[section]["properties"][key]["default"] == defaults[field], (section, key)
    # the calibrated stiffness and the integrator chosen by the work-precision study
    assert (Params().E, Params().integrator, Params().dt) == (1.8e5, "rkc1", 1e-3)


def test_bad_run_arguments_and_config_keys_raise():
    with pytest.raises(ValueError, match=r"t_end=-1.0 is out of range: allowed t_end >= 0"):
        simulate(SMALL, -1.0)
    with pytest.raises(ValueError, match="snapshot_every=0"):
        simulate(SMALL, 1.0, snapshot_every=0)
    with pytest.raises(ValueError, match=r"unknown config key model.stiffness"):
        Params.from_config({"model": {"stiffness": 3}})
    p = Params.from_config({"model": {"E": 500.0}, "integrator": {"name": "euler", "dt": 1e-3},
                            "analysis": {"tolerance": 0.1}}, P=0.5, seed=None)
    assert (p.E, p.dt, p.P, p.seed) == (500.0, 1e-3, 0.5, 0)


@pytest.mark.timeout(60)
def test_unwritable_output_fails_before_the_simulation(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    huge = Params(domain=1e6)  # would run for days if it started
    with pytest.raises(PermissionError, match="cannot write output"):
        simulate(huge, 1e6, out=blocker / "out.nc")


def test_cli_writes_trajectory_and_reports_bad_input(tmp_path, capsys):
    cfg = tmp_path / "run.yaml"
    cfg.write_text(yaml.safe_dump({
        "model": {"E": 1.0e4, "sigma_g": 0.2, "sigma_theta": 0.01, "kappa": 1.0},
        "integrator": {"name": "euler", "dt": 2.0e-4},
        "simulation": {"snapshot_every": 0.25, "checkpoint_minutes": 5.0, "t_end": 9.0},
        "analysis": {"tolerance": 0.05},
    }))
    out = tmp_path / "cell" / "traj.nc"
    args = ["simulate", "--config", str(cfg), "--P", "0.5", "--a-d", "3", "--domain", "8",
            "--seed", "9", "--t-end", "1", "--out", str(out), "--threads", "1", "--quiet"]
    assert main(args) == 0
    traj = open_trajectory(out)
    assert traj.n_frames == 5 and traj.attrs["dt"] == 2e-4 and traj.attrs["a_d"] == 3.0
    assert traj.attrs["seed"] == 9 and traj.attrs["P"] == 0.5
    capsys.readouterr()
    assert main([*args[:4], "3", *args[5:]]) == 2  # --P 3
    err = capsys.readouterr().err
    assert "P=3.0 is out of range" in err and "[0, 2]" in err
    # the config file itself is validated against the schema before any work
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"simulation": {"t_end": -1, "snapshot_evry": 1}}))
    assert main(["simulate", "--config", str(bad), "--out", str(tmp_path / "x.nc")]) == 2
    err = capsys.readouterr().err
    assert "simulation.t_end' = -1" in err and "snapshot_evry" in err
    assert not (tmp_path / "x.nc").exists()


@pytest.mark.slow
@pytest.mark.parametrize(("P", "dt"), [(0.0, 5e-5), (2.0, 5e-5)])
def test_sharp_cornered_colonies_fill_a_d30_disk_stably(P, dt):
    """Hard cases: r_c = 0 cores. Colony reaches the rim, no NaN (a blow-up raises), bounded
    overlap, no agent moving or turning much in one step (Euler; for rkc1 see
    tests/test_integrators.py).

    Measured (seed 5) with the blended contact: P = 0 and P = 2 need dt = 5e-5; at dt = 1e-4
    Euler turns single agents by > 0.05 rad per step (P = 0: up to 0.38 rad). Flat-tipped
    P = 0 colonies grow as long columns that leave through the rim, so at t = 7.5 they hold
    fewer agents (~190) than a packed disk (~470): the count threshold is 150.
    """
    p = Params(P=P, a_d=4.0, domain=30.0, seed=5, E=1.0e4, integrator="euler", dt=dt)
    ds = simulate(p, 7.5, snapshot_every=0.5)
    a = ds.attrs
    assert a["n_removals"] > 0  # the colony has reached the rim
    assert int(ds["count"].values[-1]) > 150
    assert a["max_overlap"] < 0.15 * p.width
    # a step shorter than half the skin (0.2 w) cannot jump past a neighbour
    assert a["integrator_max_step_displacement"] < 0.2 * p.width
    assert a["integrator_large_rotation_steps"] == 0


def test_heun_run_resumes_bit_identically_too(tmp_path):
    p = SMALL.replace(integrator="heun", dt=2e-4, domain=10.0, E=1.0e4)
    ref = simulate(p, 3.0, snapshot_every=0.5)
    out = tmp_path / "h.nc"
    with pytest.raises(SimulationInterrupted):
        simulate(p, 3.0, snapshot_every=0.5, out=out, checkpoint_minutes=1e-9,
                 stop_after_checkpoints=3)
    ds = simulate(p, 3.0, snapshot_every=0.5, out=out)
    assert ds.attrs["integrator"] == "heun" and ds.attrs["integrator_rhs_evals"] == 2 * ds.attrs[
        "integrator_steps"]
    for k in ("time", "count", *AGENT_VARS):
        assert np.array_equal(ds[k].values, ref[k].values), k


def test_damaged_checkpoint_is_a_clear_error(tmp_path):
    out = tmp_path / "d.nc"
    out.with_name("d.nc.ckpt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="is unreadable.*delete it"):
        simulate(SMALL, 1.0, out=out)
