"""Per-cell statistics files, tolerance sweep, aggregation, CLI and tracking
(microdomains.analysis, microdomains.tracking, cli/analyse.py, cli/aggregate.py)."""

import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from microdomains import stats as st
from microdomains.analysis import (
    FIT_COLUMNS,
    PHASE_COLUMNS,
    AnalysisSettings,
    aggregate,
    analyse_trajectory,
    fit_table,
    open_stats,
    phase_table,
    stationary_window,
    tolerance_sweep,
    write_stats,
)
from microdomains.cli import main
from microdomains.clusters import find_clusters
from microdomains.tracking import lineage_masks, track_domain, track_lineage
from microdomains.trajectory import write_trajectory

A_D = 4.0
W = math.sqrt(2.0 / A_D)
L_D = A_D * W
EPS = 0.02
FAST = AnalysisSettings(bootstrap_n=20)


def _frame(x, y, theta, length, ids, parents):
    n = len(x)
    return {"x": np.asarray(x, float), "y": np.asarray(y, float),
            "theta": np.asarray(theta, float), "length": np.asarray(length, float),
            "id": np.asarray(ids, np.int64), "parent_id": np.asarray(parents, np.int64),
            "birth_time": np.zeros(n), "growth_rate": np.ones(n), "overlap": np.zeros(n)}


def synth_trajectory(path, *, n_frames=14, n_max=120, a_d=A_D, P=1.0, domain=20.0, seed=0):
    """N(t) = min(n_max, e^t) random agents (nematic-ish), frame 0 empty; snapshots every 0.5."""
    rng = np.random.default_rng(seed)
    w = math.sqrt(2.0 / a_d)
    times, frames, nid = [], [], 0
    for k in range(n_frames):
        n = 0 if k == 0 else int(min(n_max, math.exp(0.5 * k)))
        r = 0.5 * domain * np.sqrt(rng.random(n)) * 0.95
        phi = rng.uniform(0, 2 * math.pi, n)
        frames.append(_frame(r * np.cos(phi), r * np.sin(phi), rng.normal(0.3, 0.05, n),
                             rng.uniform(a_d * w / 2, a_d * w, n), np.arange(nid, nid + n),
                             np.full(n, -1)))
        nid += n
        times.append(0.5 * k)
    write_trajectory(path, times, frames, {"P": P, "a_d": a_d, "domain": domain, "width": w,
                                           "seed": seed})
    return path


@pytest.fixture(scope="module")
def traj_path(tmp_path_factory):
    return synth_trajectory(tmp_path_factory.mktemp("traj") / "traj.nc")


@pytest.fixture(scope="module")
def stats_ds(traj_path):
    return analyse_trajectory(traj_path, FAST, replicate=2)


# ----------------------------------------------------------------------------- stats file
def test_stats_file_holds_per_frame_pooled_and_radial_counts_consistently(stats_ds, traj_path):
    ds = stats_ds
    from microdomains.trajectory import open_trajectory

    traj = open_trajectory(traj_path)
    assert ds.sizes["frame"] == traj.n_frames and ds.sizes["s_bin"] == 50
    np.testing.assert_array_equal(ds.n_agents, np.diff(traj.offsets))
    np.testing.assert_array_equal(ds.counts_by_time.sum("s_bin"), ds.n_clusters)
    m = ds.stationary.values.astype(bool)
    np.testing.assert_array_equal(ds.counts, ds.counts_by_time[m].sum("frame"))
    np.testing.assert_array_equal(ds.counts_by_radius.sum("r_bin"), ds.counts)
    assert float(ds.mean_size) == pytest.approx(float(ds.sum_s[m].sum() / ds.n_clusters[m].sum()))
    assert float(ds.aw_mean_size) == pytest.approx(float(ds.sum_s2[m].sum() / ds.sum_s[m].sum()))
    pdf = st.pdf_from_counts(ds.counts.values, np.append(ds.s_lower, ds.s_upper[-1]))
    np.testing.assert_allclose(ds.pdf, pdf)
    # frame 0 is empty: zero clusters, no crash
    assert int(ds.n_clusters[0]) == 0 and int(ds.n_agents[0]) == 0
    # a frame recomputed by hand gives the stored counts
    f = traj.frame(8)
    cl = find_clusters(f["x"], f["y"], f["theta"], f["length"], P=1.0, width=W, tolerance=0.05)
    counts, _, _ = st.histogram_sizes(cl.size, st.log_bin_edges(10, 1e5))
    np.testing.assert_array_equal(ds.counts_by_time[8], counts)


def test_stats_attributes_carry_cell_settings_and_provenance(stats_ds):
    a = stats_ds.attrs
    for key in ("P", "a_d", "domain", "width", "seed", "tolerance", "bins_per_decade", "s_max",
                "radial_bins", "t_stationary", "t_fill", "stationary_rule", "bootstrap_block",
                "bootstrap_seed", "fit_rule", "code_version", "source_code_version"):
        assert key in a, key
    assert a["replicate"] == 2 and a["tolerance"] == 0.05 and a["format"] == "microdomains-stats"
    assert stats_ds["tail_weight_flag"].attrs["flag_meanings"].split()[0] == "ok"


def test_stats_roundtrip_and_deterministic(stats_ds, traj_path, tmp_path):
    write_stats(stats_ds, tmp_path / "s.nc")
    back = open_stats(tmp_path / "s.nc")
    xr.testing.assert_allclose(back.drop_attrs(), stats_ds.drop_attrs())
    again = analyse_trajectory(traj_path, FAST, replicate=2)
    xr.testing.assert_identical(again, stats_ds)


def test_open_stats_names_truncated_foreign_and_missing_files(stats_ds, traj_path, tmp_path):
    good = write_stats(stats_ds, tmp_path / "s.nc")
    cut = tmp_path / "cut.nc"
    cut.write_bytes(good.read_bytes()[:2000])
    with pytest.raises(ValueError, match="cut.nc.*not a readable netCDF"):
        open_stats(cut)
    with pytest.raises(ValueError, match="traj.nc.*not a microdomains-stats file"):
        open_stats(traj_path)
    with pytest.raises(FileNotFoundError, match="nope.nc.*analyse"):
        open_stats(tmp_path / "nope.nc")
    partial = stats_ds.drop_vars("counts_by_radius")
    write_stats(partial, tmp_path / "partial.nc")
    with pytest.raises(ValueError, match="partial.nc.*counts_by_radius"):
        open_stats(tmp_path / "partial.nc")


def test_all_empty_trajectory_gives_empty_statistics(tmp_path):
    e = np.zeros(0)
    frames = [_frame(e, e, e, e, e, e) for _ in range(4)]
    write_trajectory(tmp_path / "empty.nc", [0, 0.5, 1, 1.5], frames,
                     {"P": 1.0, "a_d": A_D, "domain": 10.0, "width": W, "seed": 1})
    ds = analyse_trajectory(tmp_path / "empty.nc", FAST)
    assert int(ds.counts.sum()) == 0 and math.isnan(float(ds.mean_size))
    assert int(ds.tail_weight_flag) == int(st.TailFlag.NO_DATA)
    assert int(ds.fit_flag) & int(st.FitFlag.TOO_FEW_POINTS)


# ----------------------------------------------------------------------------- stationary
def test_stationary_auto_rule_on_logistic_growth():
    t = np.arange(0, 20.01, 0.5)
    n = 1e4 / (1 + 1e4 * np.exp(-t))  # plateau 1e4, reaches 95 % at t = ln(1e4 * 19) = 12.15
    w = stationary_window(t, n, "auto")
    assert w.t_fill == 12.5 and w.t_start == 13.5 and w.reached
    assert w.mask.sum() == np.sum(t >= 13.5)


def test_stationary_given_start_and_errors():
    t = np.arange(0, 5.01, 0.5)
    w = stationary_window(t, np.ones_like(t), 2.0)
    assert w.mask.tolist() == (t >= 2.0).tolist()
    with pytest.raises(ValueError, match="after the last snapshot"):
        stationary_window(t, np.ones_like(t), 9.0)
    growing = stationary_window(t, np.exp(t), "auto")
    assert not growing.reached and growing.mask.any()


def test_settings_from_config_and_validation():
    cfg = {"analysis": {"tolerance": 0.1, "bootstrap": {"n": 7, "block": 3},
                        "tolerance_sweep": [0.1, 0.2], "stationary_from": 4}}
    s = AnalysisSettings.from_config(cfg)
    assert (s.tolerance, s.bootstrap_n, s.bootstrap_block, s.stationary_from) == (0.1, 7, 3, 4)
    with pytest.raises(ValueError, match="tolerance"):
        AnalysisSettings(tolerance=3.0)
    with pytest.raises(ValueError, match="stationary_from"):
        AnalysisSettings(stationary_from="soon")


# ----------------------------------------------------------------------------- sweep
def test_tolerance_sweep_is_monotone_and_matches_the_stats_file(traj_path, stats_ds):
    sw = tolerance_sweep(traj_path, FAST, tolerances=[0.02, 0.05, 0.2, 1.0])
    mean = sw.mean_size.values
    assert np.all(np.diff(mean) >= -1e-12)  # more edges can only merge clusters
    assert mean[-1] > mean[0]
    i = list(sw.tolerance.values).index(0.05)
    assert float(sw.mean_size[i]) == pytest.approx(float(stats_ds.mean_size))
    np.testing.assert_array_equal(sw.counts[i], stats_ds.counts)
    assert sw.attrs["format"] == "microdomains-tolerance-sweep"


# ----------------------------------------------------------------------------- aggregation
@pytest.fixture(scope="module")
def stats_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cells")
    out = []
    for k, (a_d, rep) in enumerate([(4.0, 0), (4.0, 1), (5.0, 0)]):
        tp = synth_trajectory(d / f"t{k}.nc", a_d=a_d, seed=k, n_frames=10)
        out.append(write_stats(analyse_trajectory(tp, FAST, replicate=rep), d / f"s{k}.nc"))
    return out


def test_aggregate_builds_grid_with_cell_dims_and_pools_replicates(stats_files):
    g = aggregate(stats_files)
    assert g.counts.dims == ("P", "a_d", "domain", "replicate", "s_bin")
    assert g.sizes["a_d"] == 2 and g.sizes["replicate"] == 2
    assert g.present.sel(a_d=5.0, replicate=1).item() == 0
    assert g.present.sum().item() == 3
    a = [open_stats(p) for p in stats_files]
    pooled = g.counts_pooled.sel(P=1.0, a_d=4.0, domain=20.0)
    np.testing.assert_array_equal(pooled, a[0].counts + a[1].counts)
    n = float(a[0].n_clusters_total + a[1].n_clusters_total)
    s1 = float(a[0].sum_s_total + a[1].sum_s_total)
    assert float(g.mean_size_pooled.sel(P=1.0, a_d=4.0, domain=20.0)) == pytest.approx(s1 / n)
    assert g.attrs["format"] == "microdomains-grid" and g["a_d"].attrs["units"] == "1"
    assert "frame" not in g.dims


def test_between_replicate_se_is_the_sample_sd_over_sqrt_n_and_nan_for_one_replicate(
        stats_files):
    g = aggregate(stats_files)
    a = [open_stats(p) for p in stats_files]
    for name in ("mean_size", "aw_mean_size", "tail_weight"):
        v = np.array([float(a[0][name]), float(a[1][name])])  # the two replicates of a_d = 4
        assert name == "tail_weight" or np.all(np.isfinite(v))  # the means always have values
        got = float(g[f"{name}_between_se"].sel(P=1.0, a_d=4.0, domain=20.0))
        if np.all(np.isfinite(v)):
            assert got == pytest.approx(np.std(v, ddof=1) / np.sqrt(2), rel=1e-12) and got > 0
        else:  # a replicate without a value (e.g. no tail data): no scatter to measure
            assert np.isnan(got)
        assert np.isnan(float(g[f"{name}_between_se"].sel(P=1.0, a_d=5.0, domain=20.0)))


def test_between_replicate_se_counts_only_replicates_with_a_value(stats_files, tmp_path):
    b = open_stats(stats_files[1]).load()
    b["aw_mean_size"] = b["aw_mean_size"] * np.nan
    write_stats(b, tmp_path / "b.nc")
    g = aggregate([stats_files[0], tmp_path / "b.nc", stats_files[2]]).sel(
        P=1.0, a_d=4.0, domain=20.0)
    assert np.isnan(float(g["aw_mean_size_between_se"]))  # one value left: no scatter
    assert float(g["mean_size_between_se"]) > 0


def test_aggregate_rejects_duplicates_and_mixed_settings(stats_files, tmp_path):
    with pytest.raises(ValueError, match="same cell"):
        aggregate([stats_files[0], stats_files[0]])
    other = open_stats(stats_files[2])
    other.attrs["tolerance"] = 0.1
    other.attrs["replicate"] = 5
    write_stats(other, tmp_path / "other.nc")
    with pytest.raises(ValueError, match="other.nc.*tolerance"):
        aggregate([stats_files[0], tmp_path / "other.nc"])


def test_tables_have_documented_columns(stats_files):
    g = aggregate(stats_files)
    ph, ft = phase_table(g), fit_table(g)
    assert tuple(ph.columns) == PHASE_COLUMNS and tuple(ft.columns) == FIT_COLUMNS
    assert len(ph) == 2 and ph.n_replicates.tolist() == [2, 1]


def test_cli_analyse_sweep_and_aggregate(traj_path, tmp_path):
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("analysis:\n  bootstrap: {n: 10}\n  tolerance_sweep: [0.05, 0.1]\n")
    out = tmp_path / "stats.nc"
    assert main(["analyse", str(traj_path), "--config", str(cfg), "--out", str(out),
                 "--replicate", "3", "--quiet"]) == 0
    ds = open_stats(out)
    assert ds.attrs["replicate"] == 3 and ds.attrs["bootstrap_n"] == 10
    sweep = tmp_path / "tol.nc"
    assert main(["analyse", str(traj_path), "--config", str(cfg), "--tolerance-sweep",
                 "--out", str(sweep), "--quiet"]) == 0
    assert open_stats(sweep, fmt="microdomains-tolerance-sweep").sizes["tolerance"] == 2
    grid, fits, phase = tmp_path / "grid.nc", tmp_path / "fits.csv", tmp_path / "phase.csv"
    assert main(["aggregate", str(out), "--out", str(grid), "--fits", str(fits),
                 "--phase", str(phase), "--quiet"]) == 0
    assert tuple(pd.read_csv(phase).columns) == PHASE_COLUMNS
    assert tuple(pd.read_csv(fits).columns) == FIT_COLUMNS
    assert (tmp_path / "fits.nc").exists() and (tmp_path / "phase.nc").exists()
    assert open_stats(grid, fmt="microdomains-grid").sizes["replicate"] == 1
    # a bad input file is a clean error (exit code 2), naming the file
    assert main(["aggregate", str(traj_path), "--out", str(grid), "--quiet"]) == 2


# ----------------------------------------------------------------------------- tracking
def test_lineage_split_in_two_is_reported():
    # frame 0: cluster 0 = agents {1, 2}; frame 1: 1 divided into 3, 4; frame 2: the
    # daughters {3, 4} sit in cluster 0, the undivided 2 in cluster 1 (plus strangers)
    ids = [np.array([1, 2, 9]), np.array([3, 4, 2, 9]), np.array([3, 4, 2, 9, 20])]
    parents = [np.array([-1, -1, -1]), np.array([1, 1, -1, -1]), np.array([1, 1, -1, -1, 9])]
    labels = [np.array([0, 0, 1]), np.array([0, 0, 0, 1]), np.array([0, 0, 1, 2, 0])]
    areas = [np.array([2.0, 2.0, 1.0]), np.array([1.0, 1.0, 2.0, 1.0]),
             np.array([1.0, 1.0, 2.0, 1.0, 3.0])]
    masks = lineage_masks(ids, parents, 0, labels[0] == 0)
    assert [m.tolist() for m in masks] == [[True, True, False], [True, True, True, False],
                                           [True, True, True, False, False]]
    tab = track_lineage(ids, parents, labels, 0, 0, times=[0, 0.5, 1.0], areas=areas)
    assert tab.frame.tolist() == [0, 1, 2, 2]
    last = tab[tab.frame == 2]
    assert last.cluster.tolist() == [0, 1] and last.n_tracked.tolist() == [2, 1]
    assert last.s_tracked.tolist() == [2.0, 2.0] and last.fraction.sum() == pytest.approx(1.0)
    assert last.cluster_size.tolist() == [5.0, 2.0]  # cluster 0 also holds stranger 20
    assert last.purity.tolist() == [pytest.approx(0.4), 1.0]
    with pytest.raises(ValueError, match="no cluster 5"):
        track_lineage(ids, parents, labels, 0, 5)


def test_track_domain_follows_a_stack_that_divides_and_splits(tmp_path):
    L = 0.8 * L_D
    ys = np.arange(4) * (W - EPS)
    f0 = _frame(np.zeros(4), ys, np.zeros(4), np.full(4, L), [0, 1, 2, 3], [-1] * 4)
    # agents 0 and 1 divide (daughters overlap tip to tip), all still one stack
    dx = L / 4 - EPS / 2
    x1 = [-dx, dx, -dx, dx, 0.0, 0.0]
    y1 = [ys[0], ys[0], ys[1], ys[1], ys[2], ys[3]]
    ln1 = [L / 2] * 4 + [L, L]
    f1 = _frame(x1, y1, np.zeros(6), ln1, [10, 11, 12, 13, 2, 3], [0, 0, 1, 1, -1, -1])
    # the daughters move away: two stacks; a stranger (id 50) far away
    y2 = [ys[0] - 0.6, ys[0] - 0.6, ys[1] - 0.6, ys[1] - 0.6, ys[2], ys[3], 0.0]
    f2 = _frame([*x1, 6.0], y2, np.zeros(7), [*ln1, L], [10, 11, 12, 13, 2, 3, 50],
                [0, 0, 1, 1, -1, -1, -1])
    path = write_trajectory(tmp_path / "split.nc", [0.0, 0.5, 1.0], [f0, f1, f2],
                            {"P": 1.0, "a_d": A_D, "domain": 20.0, "width": W, "seed": 0})
    tr = track_domain(path, 0.0, 0)
    tab = tr.table
    assert tab[tab.frame == 0].n_tracked.tolist() == [4]
    assert tab[tab.frame == 1].n_tracked.tolist() == [6]
    last = tab[tab.frame == 2]
    assert sorted(last.n_tracked.tolist()) == [2, 4]  # split in two
    assert last.purity.tolist() == [1.0, 1.0]  # the stranger is in neither
    assert tr.masks[2].tolist() == [True] * 6 + [False]
    assert len(tr.labels) == 3


def test_pooled_se_is_the_bootstrap_times_the_inflation_measured_between_replicates(
        stats_files, monkeypatch):
    a = [open_stats(p) for p in stats_files]
    cell = {"P": 1.0, "a_d": 4.0, "domain": 20.0}
    g = aggregate(stats_files)  # one cell with two replicates: too few dof, nothing applied
    for name in ("mean_size", "aw_mean_size", "tail_weight", "pdf"):
        o = {"observable": name}
        assert int(g.se_inflation_dof.sel(**o)) < st.SE_INFLATION_MIN_DOF
        assert float(g.se_inflation_applied.sel(**o)) == 1.0
        np.testing.assert_array_equal(g[f"{name}_pooled_se"], g[f"{name}_pooled_se_bootstrap"])
    monkeypatch.setattr("microdomains.stats.SE_INFLATION_MIN_DOF", 1)
    g = aggregate(stats_files)
    v = np.array([float(a[0].mean_size), float(a[1].mean_size)])
    se = np.array([float(a[0].mean_size_se), float(a[1].mean_size_se)])
    factor = math.sqrt(np.var(v, ddof=1) / np.mean(se**2))  # one group: its own ratio
    o = {"observable": "mean_size"}
    assert float(g.se_inflation_factor.sel(**o)) == pytest.approx(factor, rel=1e-12)
    boot = math.sqrt(np.sum(se**2)) / 2
    assert float(g.mean_size_pooled_se_bootstrap.sel(**cell)) == pytest.approx(boot, rel=1e-12)
    assert float(g.mean_size_pooled_se.sel(**cell)) == pytest.approx(
        max(factor, 1.0) * boot, rel=1e-12)
    p = g.pdf_pooled_se.sel(**cell).values
    pb = g.pdf_pooled_se_bootstrap.sel(**cell).values
    ok = np.isfinite(pb)
    np.testing.assert_allclose(p[ok], float(g.se_inflation_applied.sel(observable="pdf"))
                               * pb[ok], rtol=1e-12)


def test_fit_pooled_se_is_the_model_error_times_the_inflation_of_the_replicates_fits(
        stats_files, monkeypatch, tmp_path):
    # replicates with fits set by hand: two usable, one degenerate (left out), one cell apart
    fits = [([1.0, 10.0, 0.5, 2.0], [0.1, 1.0, 0.05, 0.1], 0),
            ([1.3, 12.0, 0.4, 2.3], [0.1, 2.0, 0.05, 0.1], 0),
            ([9.0, 90.0, 9.0, 9.0], [0.1, 1.0, 0.05, 0.1], int(st.FitFlag.AT_BOUND))]
    files = []
    for k, (v, e, flag) in enumerate(fits):
        b = open_stats(stats_files[min(k, 1)]).load()
        b.attrs["replicate"] = k
        b["fit_value"] = b["fit_value"].copy(data=v)
        b["fit_se"] = b["fit_se"].copy(data=e)
        b["fit_flag"] = b["fit_flag"].copy(data=np.int16(flag))
        files.append(write_stats(b, tmp_path / f"r{k}.nc"))
    monkeypatch.setattr("microdomains.stats.SE_INFLATION_MIN_DOF", 1)
    g = aggregate(files)
    for k, name in enumerate(st.FIT_PARAMS):
        v = np.array([fits[0][0][k], fits[1][0][k]])
        e = np.array([fits[0][1][k], fits[1][1][k]])
        o = {"observable": f"fit_{name}"}
        assert int(g.se_inflation_dof.sel(**o)) == 1
        want = math.sqrt(np.var(v, ddof=1) / np.mean(e**2))
        assert float(g.se_inflation_factor.sel(**o)) == pytest.approx(want, rel=1e-12)
        assert float(g.se_inflation_applied.sel(**o)) == pytest.approx(max(want, 1.0))
        model = g.fit_pooled_se_model.isel(param=k).values
        np.testing.assert_array_equal(g.fit_pooled_se.isel(param=k).values,
                                      model * max(want, 1.0))


def test_pooled_se_says_whether_it_was_calibrated(stats_files, monkeypatch):
    g = aggregate(stats_files)  # too few replicates
    assert "not calibrated" in g.mean_size_pooled_se.attrs["long_name"]
    assert "not calibrated" in g.fit_pooled_se.attrs["long_name"]
    monkeypatch.setattr("microdomains.stats.SE_INFLATION_MIN_DOF", 1)
    g = aggregate(stats_files)
    assert "measured" in g.mean_size_pooled_se.attrs["long_name"]
    assert "not calibrated" not in g.mean_size_pooled_se.attrs["long_name"]
