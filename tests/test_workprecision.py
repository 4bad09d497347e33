"""The work-precision study as jobs (microdomains.workprecision, .criterion and the CLI)."""

import json
import math

import numpy as np
import pytest

from microdomains import criterion as cr
from microdomains import workflow as wf
from microdomains import workprecision as wp
from microdomains.cli import main as cli_main
from microdomains.sim import Params
from microdomains.sim.integrators import make_integrator

FIT = ["rkc1 dt=0.001", "rkc1 dt=0.0003", "rkc1 dt=0.0001"]


def _synthetic(rng, a, b, sigma, labels, seeds, noise):
    """Window records y = a_seed + b dt + N(0, sigma) for every observable."""
    recs = []
    for lab in labels:
        dt = wp.setting_dt(lab)
        for s in seeds:
            for k in range(noise):
                rec = {"setting": lab, "seed": s, "rng": wp.RNG_OFFSET + k,
                       "wall_per_time": 1.0, "rhs_per_time": 1.0, "rejected_steps": 0.0}
                for o in wp.OBS:
                    rec[o] = a[s] + b * dt + sigma * rng.standard_normal()
                recs.append(rec)
    return recs


def test_setting_slugs_are_unique_and_file_safe():
    labels = [s[0] for s in wp.SETTINGS + wp.REFERENCE]
    slugs = [wp.setting_slug(x) for x in labels]
    assert len(set(slugs)) == len(slugs)
    assert all(all(c.isalnum() or c in "._-" for c in s) for s in slugs), slugs


def test_default_setting_is_what_the_package_defaults_run():
    """The study measures the default under DEFAULT_SETTING: its integrator, step and guards
    must be Params()'s and the integrator's, or the README's numbers describe another one."""
    _, name, kw, overrides = wp.setting(wp.DEFAULT_SETTING)
    p = Params()
    assert (name, kw) == (p.integrator, {"dt": p.dt})
    integ = make_integrator(p)
    assert overrides == wp.GUARDS_DEFAULT
    for attr, value in overrides.items():
        assert getattr(integ, attr) == value, attr
    # the points of the dt -> 0 fit pin other guards, so they are not the default
    assert wp.GUARDS_FIT["damping"] != integ.damping


def test_dt_fit_is_exact_on_noiseless_windows():
    a = {1: 4.7, 2: 4.9}
    recs = _synthetic(np.random.default_rng(0), a, 3.0, 0.0, FIT, [1, 2], 2)
    recs[0]["mean"] += 1e-9  # one residual, so sigma_w is defined
    fit = cr.dt_fit(recs)
    for k in wp.OBS:
        assert fit[k]["slope"] == pytest.approx(3.0, abs=1e-5)
        assert fit[k]["ref"][1] == pytest.approx(4.7, abs=1e-8)
        assert fit[k]["ref"][2] == pytest.approx(4.9, abs=1e-8)


def test_fit_and_deviation_standard_errors_match_their_scatter_over_replicates():
    """Monte Carlo: the stated se(b) and the se of a variant's deviation (windows' noise plus
    the fitted reference's own) are the standard deviations of the estimates over many
    synthetic studies, within 10 %; without the reference term the deviation's se would be
    ~30 % too small here."""
    rng = np.random.default_rng(1)
    a, b, sigma = {1: 4.7, 2: 4.9}, 5.0, 0.02
    slopes, devs, se_b, se_d = [], [], [], []
    variant = wp.DEFAULT_SETTING
    for _ in range(800):
        recs = _synthetic(rng, a, b, sigma, FIT, [1, 2], 3)
        var = _synthetic(rng, a, 0.0, sigma, [variant], [1, 2], 3)  # no bias
        fit = cr.dt_fit(recs + var)
        slopes.append(fit["mean"]["slope"])
        se_b.append(fit["mean"]["se_slope"])
        d, s = cr.deviation(fit, var, "mean")
        devs.append(d)
        se_d.append(s)
    assert np.std(slopes) == pytest.approx(np.mean(se_b), rel=0.1)
    assert np.mean(devs) == pytest.approx(0.0, abs=3 * np.std(devs) / math.sqrt(len(devs)))
    assert np.std(devs) == pytest.approx(np.mean(se_d), rel=0.1)
    assert np.std(devs) > 1.2 * sigma / math.sqrt(6)  # the reference's own error matters


def test_dt_fit_refuses_windows_of_two_scenes_with_one_seed():
    recs = _synthetic(np.random.default_rng(4), {1: 1.0}, 0.0, 0.1, FIT, [1], 2)
    for i, r in enumerate(recs):
        r["scene_digest"] = "a" if i % 2 else "b"
    with pytest.raises(ValueError, match="different scenes"):
        cr.dt_fit(recs)
    for r in recs[1:]:  # records from before digests are one unknown scene
        r.pop("scene_digest")
    with pytest.raises(ValueError, match="unknown"):
        cr.dt_fit(recs)
    recs[0].pop("scene_digest")
    assert cr.dt_fit(recs)["n_windows"] == len(recs)


def test_dt_fit_refuses_a_single_step():
    recs = _synthetic(np.random.default_rng(2), {1: 1.0}, 0.0, 0.1, ["rkc1 dt=0.001"], [1], 4)
    with pytest.raises(ValueError, match="at least two steps"):
        cr.dt_fit(recs)


def test_verdict_and_windows_needed():
    assert cr.verdict(0.001, 0.001, 0.004) == "met"  # 0.001 + 0.002 < 0.004
    assert cr.verdict(0.010, 0.001, 0.004) == "not met"
    assert cr.verdict(0.002, 0.002, 0.004) == "not shown"
    # se ~ 1/sqrt(n): 2 se must shrink from 0.004 to the gap 0.002 -> 4x the windows
    assert cr.windows_needed(0.002, 0.002, 10, 0.004) == 40
    assert math.isinf(cr.windows_needed(0.004, 0.001, 10, 0.004))


def test_assess_finds_a_biased_variant_and_passes_an_unbiased_one():
    rng = np.random.default_rng(3)
    a = {1: 4.7, 2: 4.9}
    recs = _synthetic(rng, a, 0.0, 0.002, FIT, [1, 2], 6)
    recs += _synthetic(rng, {s: v + 0.05 for s, v in a.items()}, 0.0, 0.002,
                       ["rkc1 dt=0.001 guards 1/0.4"], [1, 2], 6)
    recs += _synthetic(rng, a, 0.0, 0.002, [wp.DEFAULT_SETTING], [1, 2], 6)
    res = cr.assess(recs, 0.6, se_cell={"mean": 0.02, "amean": 0.02, "a10": 0.02})
    rows = {r["setting"]: r for r in res["rows"]}
    assert res["bound"]["mean"] == pytest.approx(0.004)
    assert rows["rkc1 dt=0.001 guards 1/0.4"]["verdict_mean"] == "not met"
    assert rows["rkc1 dt=0.001 guards 1/0.4"]["err_mean"] == pytest.approx(0.05, abs=0.004)
    assert rows[wp.DEFAULT_SETTING]["verdict_mean"] == "met"
    md = cr.report_markdown(res, {"P": 1.0})
    assert "not met" in md and wp.DEFAULT_SETTING in md


def test_config_section_is_checked_before_any_job():
    cfg = wf.validate_config({"work_precision": {}})["work_precision"]
    assert cfg["E"] == wf.validate_config({})["model"]["E"]  # model.E by default
    assert "work_precision" not in wf.validate_config({})  # absent: not run
    with pytest.raises(wf.ConfigError, match="unknown work-precision setting"):
        wf.validate_config({"work_precision": {"settings": ["rkc1 dt=0.001", "rk4"]}})
    with pytest.raises(wf.ConfigError, match="needs two or more"):
        wf.validate_config({"work_precision": {"settings": [wp.DEFAULT_SETTING,
                                                            "rkc1 dt=0.001"]}})
    with pytest.raises(wf.ConfigError, match="degree of freedom"):
        wf.validate_config({"work_precision": {"scenes": 1, "noise": 1,
                                               "settings": ["rkc1 dt=0.001", "rkc1 dt=0.0003"]}})
    with pytest.raises(wf.ConfigError, match="every"):
        wf.validate_config({"work_precision": {"window": 0.1, "every": 0.2}})


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("wp") / "scene.npz"
    assert cli_main(["workprecision", "scene", "--P", "1", "--a-d", "4", "--domain", "8",
                     "--E", "1e4", "--seed", "3", "--t", "3.5", "--out", str(path),
                     "--quiet"]) == 0
    return path


def test_scene_file_keeps_state_and_provenance(scene_file):
    state, meta = wp.load_scene(scene_file)
    assert meta["seed"] == 3 and meta["domain"] == 8 and meta["E"] == 1e4
    assert meta["code_version"] and meta["n_alive"] == state.n_alive > 10
    assert state.t == pytest.approx(3.5) and state.alive.all()
    # the same protocol in-process gives the same agents
    again = wp.grow_scene(1.0, 4.0, 8.0, 1e4, 3, 3.5)
    assert np.array_equal(again.x[: again.n], state.x[: state.n])
    assert wp.scene_digest(again) == wp.scene_digest(state) == meta["digest"]
    other = wp.grow_scene(1.0, 4.0, 8.0, 1e4, 4, 3.5)
    assert wp.scene_digest(other) != meta["digest"]


def test_load_scene_refuses_a_file_without_provenance(tmp_path):
    path = tmp_path / "bare.npz"
    np.savez(path, state_x=np.zeros(1))
    with pytest.raises(ValueError, match="no 'meta' entry"):
        wp.load_scene(path)
    with pytest.raises(FileNotFoundError, match="workprecision scene"):
        wp.load_scene(tmp_path / "missing.npz")


@pytest.fixture(autouse=True)
def _keep_thread_count():
    """The CLI sets numba's thread count for its process; give it back to the suite's."""
    import numba

    before = numba.get_num_threads()
    yield
    numba.set_num_threads(before)


def _window(scene_file, out, setting, rng, threads):
    assert cli_main(["workprecision", "window", "--scene", str(scene_file), "--setting",
                     setting, "--rng", str(rng), "--discard", "0.05", "--length", "0.2",
                     "--every", "0.1", "--threads", str(threads), "--out", str(out)]) == 0
    return json.loads(out.read_text())


def test_window_is_deterministic_for_any_thread_count(scene_file, tmp_path):
    a = _window(scene_file, tmp_path / "a.json", wp.DEFAULT_SETTING, 1000, 1)
    b = _window(scene_file, tmp_path / "b.json", wp.DEFAULT_SETTING, 1000, 2)
    c = _window(scene_file, tmp_path / "c.json", wp.DEFAULT_SETTING, 1001, 1)
    skip = {"wall_per_time", "threads"}
    assert {k: v for k, v in a.items() if k not in skip} == {
        k: v for k, v in b.items() if k not in skip}
    assert a["frames"] != c["frames"]  # other division noise, another window
    assert len(a["frames"]["mean"]) == 2 and a["seed"] == 3 and a["scene_meta"]["E"] == 1e4
    assert a["code_version"] and sum(a["counts"]) > 0


def test_window_observables_are_those_of_the_cluster_sizes():
    sizes = np.array([1.0, 2.0, 12.0, 1.0])
    obs = wp.observables(sizes)
    assert obs["mean"] == pytest.approx(4.0)
    assert obs["amean"] == pytest.approx((1 + 4 + 144 + 1) / 16)
    assert obs["a10"] == pytest.approx(12 / 16)


def test_report_of_windows_and_its_refusals(scene_file, tmp_path):
    recs = []
    for lab in ("rkc1 dt=0.001", "rkc1 dt=0.0003"):
        for k in range(2):
            out = tmp_path / f"{wp.setting_slug(lab)}_{k}.json"
            _window(scene_file, out, lab, 1000 + k, 1)
            recs.append(str(out))
    out_json, out_md = tmp_path / "r.json", tmp_path / "r.md"
    args = ["workprecision", "report", *recs, "--length", "0.2", "--out-json", str(out_json),
            "--out-md", str(out_md)]
    assert cli_main(args) == 0
    res = json.loads(out_json.read_text())
    assert {r["setting"] for r in res["rows"]} == {"rkc1 dt=0.001", "rkc1 dt=0.0003"}
    assert res["meta"]["domain"] == 8 and res["se_cell_source"] == "window noise"
    assert "| rkc1 dt=0.001 |" in out_md.read_text()
    # windows of another length are not pooled; a bad --se-cell is named
    assert cli_main(args[:-4] + ["--length", "0.3"] + args[-4:]) == 2
    assert cli_main(args + ["--se-cell", '{"nope": 1}']) == 2
    assert cli_main(["workprecision", "window", "--scene", str(scene_file), "--setting",
                     "rk4", "--rng", "1000", "--discard", "0", "--length", "0.1",
                     "--every", "0.1", "--out", str(tmp_path / "x.json")]) == 2
    assert not (tmp_path / "x.json").exists()
