"""Figures, movies and the figures CLI (microdomains.figures, microdomains.cli.figures).

Most tests draw from a small *synthetic* run: hand-made trajectories (patches of aligned agents
on a lattice, growing in time) for every cell of config/test.yaml, put through the real
analysis, aggregation and master-equation solver. The tests marked ``workflow`` check the
figures and movies that the test config's Snakemake run produced (session fixture).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from microdomains import workflow as wf  # noqa: E402
from microdomains.figures import FIGURES, colony, render, style  # noqa: E402
from microdomains.figures.data import FigureData, MissingData  # noqa: E402
from microdomains.shapes import outline  # noqa: E402
from microdomains.trajectory import open_trajectory, write_trajectory  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TEST_CONFIG = ROOT / "config" / "test.yaml"
N_FRAMES = 8
#: a drawn figure must have at least this fraction of non-white pixels, and some variance
MIN_INK = 0.01
MIN_STD = 5.0


# --------------------------------------------------------------------------------------------
# synthetic inputs
# --------------------------------------------------------------------------------------------
def synthetic_frames(P: float, a_d: float, domain: float, n_frames: int = N_FRAMES, seed=0):
    """Frames of a colony growing into the disk: lattice sites (persistent ids) filled out to
    radius R(t), grouped into square patches of one random orientation each (microdomains)."""
    rng = np.random.default_rng(seed)
    w = math.sqrt(2.0 / a_d)
    L_d = a_d * w
    dx, dy = 0.7 * L_d, 0.97 * w
    R = 0.5 * domain
    nx, ny = int(2 * R / dx) + 1, int(2 * R / dy) + 1
    gx, gy = np.meshgrid((np.arange(nx) - nx // 2) * dx, (np.arange(ny) - ny // 2) * dy)
    gx, gy = gx.ravel(), gy.ravel()
    ids = np.arange(len(gx), dtype=np.int64)
    patch = 2.5 * L_d
    key = (np.floor(gx / patch) * 1000 + np.floor(gy / patch)).astype(np.int64)
    _, inv = np.unique(key, return_inverse=True)
    patch_angle = rng.uniform(-0.25, 0.25, inv.max() + 1)
    theta = patch_angle[inv] + rng.normal(0.0, 0.005, len(gx))
    length = rng.uniform(0.5 * L_d, L_d, len(gx))
    r = np.hypot(gx, gy)
    times, frames = [], []
    for k in range(n_frames):
        radius = R * min(1.0, 0.15 + k / (n_frames - 3))
        m = r < radius - 0.5 * L_d if k else np.argsort(r)[:1]
        sel = np.flatnonzero(m) if k else m
        n = len(sel)
        frames.append({
            "x": gx[sel] + rng.normal(0, 0.01, n), "y": gy[sel] + rng.normal(0, 0.01, n),
            "theta": theta[sel], "length": length[sel], "id": ids[sel],
            "parent_id": np.full(n, -1, np.int64), "birth_time": np.zeros(n),
            "growth_rate": np.ones(n), "overlap": np.zeros(n),
        })
        times.append(0.5 * k)
    attrs = {"P": P, "a_d": a_d, "domain": domain, "width": w, "seed": seed}
    return times, frames, attrs


@pytest.fixture(scope="module")
def synthetic_run(tmp_path_factory):
    """(config, run_dir): every input of every figure of config/test.yaml, synthetic."""
    from microdomains import analysis, master

    base = tmp_path_factory.mktemp("figs")
    config = wf.load_config(TEST_CONFIG)
    config["run"] = "synthetic"
    run_dir = base / "results" / "synthetic"
    settings = analysis.AnalysisSettings.from_config(config)
    stats_paths = []
    sweep_cells = set(wf.figure_cells(config, "supp5"))
    for i, cell in enumerate(wf.cells(config)):
        d = run_dir / "cells" / cell.key
        times, frames, attrs = synthetic_frames(cell.P, cell.a_d, cell.domain, seed=i)
        write_trajectory(d / "traj.nc", times, frames, attrs)
        ds = analysis.analyse_trajectory(d / "traj.nc", settings, replicate=cell.rep)
        analysis.write_stats(ds, d / "stats.nc")
        stats_paths.append(d / "stats.nc")
        if cell in sweep_cells:
            analysis.write_stats(analysis.tolerance_sweep(d / "traj.nc", settings),
                                 d / "tolerance.nc")
    grid = analysis.aggregate(stats_paths)
    from microdomains.provenance import write_netcdf

    write_netcdf(grid, run_dir / "grid.nc")
    analysis.write_table(analysis.fit_table(grid), run_dir / "tables" / "fits.csv")
    analysis.write_table(analysis.phase_table(grid), run_dir / "tables" / "phase.csv")
    write_netcdf(master.solve_cases(config.get("master")), run_dir / "master" / "master.nc")
    return config, run_dir


def _png_sanity(png: Path, size_inches=None):
    img = plt.imread(png)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100, img.shape
    rgb = img[..., :3] * 255.0
    ink = float(np.mean(rgb.min(axis=-1) < 240))
    assert ink > MIN_INK, f"{png} is (nearly) blank: {ink:.3%} ink"
    assert float(rgb.std()) > MIN_STD, f"{png} has no contrast"
    if size_inches is not None:
        expect = np.round(np.array(size_inches)[::-1] * style.PNG_DPI)
        assert np.allclose(img.shape[:2], expect, atol=2), (img.shape, expect)
    return img


def _axes_have_units(fig):
    """Every visible axis with tick labels has a label (quantity and, if not
    dimensionless, a unit in parentheses)."""
    for ax in fig.axes:
        if not ax.get_visible() or ax.name == "polar":
            continue
        for axis, get in ((ax.xaxis, ax.get_xlabel), (ax.yaxis, ax.get_ylabel)):
            labelled = [t for t in axis.get_ticklabels() if t.get_visible() and t.get_text()]
            ticks_on = axis.get_tick_params()["labelbottom" if axis is ax.xaxis else
                                              "labelleft"] if hasattr(axis, "get_tick_params") \
                else True
            if labelled and ticks_on and axis.get_visible() and ax.axison:
                shared = (ax.get_shared_y_axes() if axis is ax.yaxis else
                          ax.get_shared_x_axes()).get_siblings(ax)
                assert get() or any(
                    (s.get_ylabel() if axis is ax.yaxis else s.get_xlabel()) for s in shared
                ), f"unlabelled axis in {fig.get_suptitle() or ax.get_title() or ax}"


# --------------------------------------------------------------------------------------------
# colony drawing
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("P", [0.0, 0.3, 1.0, 1.4, 2.0])
def test_vectorised_outlines_equal_shapes_outline(P):
    rng = np.random.default_rng(1)
    w = math.sqrt(2.0 / 3.0)
    n = 12
    x, y = rng.normal(size=n), rng.normal(size=n)
    th = rng.uniform(-4, 4, n)
    L = w * rng.uniform(1.0001, 6.0, n)
    polys = colony.agent_polygons(x, y, th, L, P=P, width=w, n_arc=5)
    for i in range(n):
        ref = outline(P, L[i], w, 5)  # brute force: one agent at a time, body frame
        c, s = math.cos(th[i]), math.sin(th[i])
        ref = np.column_stack([x[i] + c * ref[:, 0] - s * ref[:, 1],
                               y[i] + s * ref[:, 0] + c * ref[:, 1]])
        assert polys[i].shape == ref.shape
        np.testing.assert_allclose(polys[i], ref, atol=1e-12)


def test_outlines_reject_agents_shorter_than_wide():
    with pytest.raises(ValueError, match="length"):
        colony.agent_polygons([0.0], [0.0], [0.0], [0.5], P=1.0, width=1.0)


def test_empty_frame_gives_no_polygons():
    assert colony.agent_polygons([], [], [], [], P=1.0, width=0.7).shape[0] == 0


def test_orientation_colours_have_period_pi_and_distinguish_orthogonal():
    th = np.linspace(0, math.pi, 7)
    v0, v1 = style.orientation_values(th), style.orientation_values(th + math.pi)
    np.testing.assert_allclose(np.cos(2 * math.pi * v0), np.cos(2 * math.pi * v1), atol=1e-12)
    c0, c1 = style.orientation_colors(th), style.orientation_colors(th + math.pi)
    np.testing.assert_allclose(c0, c1, atol=0.01)  # at most one step of the 256-colour table
    a, b = style.orientation_colors(np.array([0.0, math.pi / 2]))
    assert np.abs(a - b).max() > 0.3


def test_draw_colony_of_ten_thousand_agents(tmp_path):
    rng = np.random.default_rng(0)
    n = 10_000
    f = {"x": rng.uniform(-75, 75, n), "y": rng.uniform(-75, 75, n),
         "theta": rng.uniform(0, 3, n), "length": rng.uniform(1.0, 2.0, n)}
    with style.theme():
        fig, ax = plt.subplots(figsize=(3, 3))
        coll = colony.draw_colony(ax, f, P=1.5, width=0.63, extent=76, bar=20)
        assert len(coll.get_paths()) == n
        fig.savefig(tmp_path / "c.png", dpi=100)
        plt.close(fig)
    _png_sanity(tmp_path / "c.png")


def test_nice_bar_is_round():
    assert [colony.nice_bar(v) for v in (10, 25, 150)] == [2.0, 5.0, 20.0]


# --------------------------------------------------------------------------------------------
# figures from synthetic inputs
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(FIGURES))
def test_figure_renders_pdf_and_png_with_labelled_axes(name, synthetic_run, tmp_path):
    import importlib

    config, run_dir = synthetic_run
    data = FigureData(config, figure=name, run_dir=run_dir)
    mod = importlib.import_module(FIGURES[name])
    out = tmp_path / f"{name}.pdf"
    with style.theme():
        fig = mod.make(data)
        size = fig.get_size_inches()
        assert size[0] == pytest.approx(style.PAGE_WIDTH)
        _axes_have_units(fig)
        style.save(fig, out)
        plt.close(fig)
    assert out.read_bytes()[:5] == b"%PDF-" and out.stat().st_size > 5000
    _png_sanity(out.with_suffix(".png"), size)


def test_render_writes_both_files_atomically(synthetic_run, tmp_path):
    config, run_dir = synthetic_run
    paths = render("fig6", config, tmp_path / "fig6.pdf", run_dir=run_dir)
    assert [p.suffix for p in paths] == [".pdf", ".png"]
    assert not list(tmp_path.glob(".*part"))  # no temporary files left


def test_missing_trajectory_names_cell_and_command(synthetic_run, tmp_path):
    config, _ = synthetic_run
    empty = tmp_path / "results" / "synthetic"
    with pytest.raises(MissingData) as err:
        render("fig2", config, tmp_path / "fig2.pdf", run_dir=empty)
    msg = str(err.value)
    cell = wf.selection_cells(config["figures"]["fig2"]["snapshots"])[0]
    assert f"cells/{cell.key}/traj.nc" in msg
    assert "snakemake --cores 2" in msg and "figures.fig2.snapshots" in msg
    assert not (tmp_path / "fig2.pdf").exists()


def test_missing_grid_cell_names_stats_command(synthetic_run, tmp_path):
    config, run_dir = synthetic_run
    cfg = copy.deepcopy(config)
    cfg["figures"]["fig4"]["rods"]["a_d"] = [4, 7]  # a_d = 7 was never analysed
    with pytest.raises(MissingData, match=r"a_d=7.*not in .*grid\.nc.*ad7/D10/rep0/stats\.nc"):
        render("fig4", cfg, tmp_path / "fig4.pdf", run_dir=run_dir)


def test_cli_missing_master_exits_2_with_message(tmp_path, capsys, monkeypatch):
    from microdomains.cli import main

    monkeypatch.chdir(tmp_path)
    code = main(["figures", "fig6", "--config", str(TEST_CONFIG), "--out", "f/fig6.pdf"])
    assert code == 2
    err = capsys.readouterr().err
    assert "results/test/master/master.nc" in err and "snakemake" in err


def test_cli_draws_figure(synthetic_run, tmp_path):
    from microdomains.cli import main

    config, run_dir = synthetic_run
    out = tmp_path / "fig1.pdf"
    code = main(["figures", "fig1", "--config", str(TEST_CONFIG), "--run-dir", str(run_dir),
                 "--out", str(out)])
    assert code == 0 and out.exists() and out.with_suffix(".png").exists()


def test_early_frames_increase_and_stop_at_fill(synthetic_run):
    from microdomains.figures.fig1 import early_frames

    config, run_dir = synthetic_run
    cell = wf.selection_cells(config["figures"]["fig1"]["early"])[0]
    traj = open_trajectory(run_dir / "cells" / cell.key / "traj.nc")
    idx = early_frames(traj, 4)
    counts = np.diff(traj.offsets)
    assert idx == sorted(set(idx)) and counts[idx[-1]] >= 0.9 * counts.max()
    assert counts[idx[0]] < counts[idx[-1]]


# --------------------------------------------------------------------------------------------
# movies
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("ext", [".gif", ".mp4"])
def test_movie_has_one_frame_per_snapshot(synthetic_run, tmp_path, ext):
    from microdomains.figures.movie import MOVIE_PIXELS, write_movie

    config, run_dir = synthetic_run
    cell = wf.figure_cells(config, "movies")[0]
    traj = run_dir / "cells" / cell.key / "traj.nc"
    out = write_movie(traj, tmp_path / f"m{ext}")
    if ext == ".gif":
        import imageio.v3 as iio

        frames = iio.imread(out, index=None)
        assert frames.shape[:3] == (N_FRAMES, MOVIE_PIXELS, MOVIE_PIXELS)
        assert frames[-1].std() > MIN_STD
        assert np.abs(frames[-1].astype(float) - frames[0]).mean() > 1.0  # the colony grew
    else:
        import imageio.v2 as iio2

        reader = iio2.get_reader(out)
        try:
            assert reader.count_frames() == N_FRAMES
        finally:
            reader.close()


def test_movie_rejects_unknown_extension(synthetic_run, tmp_path):
    from microdomains.figures.movie import write_movie

    with pytest.raises(ValueError, match=".gif"):
        write_movie(tmp_path / "t.nc", tmp_path / "m.avi")


def test_movie_of_missing_trajectory_names_command(tmp_path):
    from microdomains.figures.movie import write_movie

    with pytest.raises(FileNotFoundError, match="snakemake --cores 2 .*traj.nc"):
        write_movie(tmp_path / "cells" / "traj.nc", tmp_path / "m.gif")


# --------------------------------------------------------------------------------------------
# the test config's workflow results
# --------------------------------------------------------------------------------------------
@pytest.mark.workflow
def test_workflow_figures_are_sane_images(workflow_run):
    out = workflow_run / "results" / "test"
    for name in FIGURES:
        pdf = out / "figures" / f"{name}.pdf"
        assert pdf.read_bytes()[:5] == b"%PDF-", pdf
        img = _png_sanity(out / "figures" / f"{name}.png")
        assert abs(img.shape[1] - style.PAGE_WIDTH * style.PNG_DPI) <= 2, (name, img.shape)


@pytest.mark.workflow
def test_workflow_movies_have_one_frame_per_snapshot(workflow_run):
    import imageio.v3 as iio

    out = workflow_run / "results" / "test"
    config = wf.load_config(TEST_CONFIG)
    for cell in wf.figure_cells(config, "movies"):
        gif = out / "movies" / (f"P{wf.fmt(cell.P)}_ad{wf.fmt(cell.a_d)}_D{wf.fmt(cell.domain)}"
                                f"_rep{cell.rep}.gif")
        traj = open_trajectory(out / "cells" / cell.key / "traj.nc")
        assert iio.imread(gif, index=None).shape[0] == traj.n_frames
