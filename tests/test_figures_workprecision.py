"""Work-precision figures (microdomains.figures.workprecision) from the committed benchmark json.

The error recomputed from the stored windows is checked against the table that the benchmark
script itself wrote (benchmarks/results/work_precision.md), and both figures are rendered
from the committed json files into tmp_path.
"""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from microdomains.figures import style  # noqa: E402
from microdomains.figures import workprecision as wp  # noqa: E402
from microdomains.figures.data import MissingData  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
TEST_CONFIG = ROOT / "config" / "test.yaml"
#: a drawn figure must have at least this fraction of non-white pixels, and some variance
MIN_INK = 0.01
MIN_STD = 5.0
#: the .md table prints err and its s.e. to 3 decimals
MD_DECIMALS = 3


def _png_sanity(png: Path, size_inches) -> None:
    img = plt.imread(png)
    assert img.ndim == 3 and img.shape[0] > 100 and img.shape[1] > 100, img.shape
    rgb = img[..., :3] * 255.0
    ink = float(np.mean(rgb.min(axis=-1) < 240))
    assert ink > MIN_INK, f"{png} is (nearly) blank: {ink:.3%} ink"
    assert float(rgb.std()) > MIN_STD, f"{png} has no contrast"
    expect = np.round(np.array(size_inches)[::-1] * style.PNG_DPI)
    assert np.allclose(img.shape[:2], expect, atol=2), (img.shape, expect)


def _md_rows(path: Path) -> dict[tuple[float, str], tuple[float, float, float]]:
    """(P, setting) -> (err, err_se, stat) of <s> from the script's markdown table."""
    out = {}
    pat = re.compile(r"^\| ([0-9.]+) \| ([a-z0-9]+ [a-z]+=[0-9.e+-]+) \| [^|]+ \| [^|]+ \| "
                     r"[^|]+ \| ([+-][0-9.]+) ± ([0-9.]+) \| ([0-9.]+) \|")
    for line in path.read_text().splitlines():
        m = pat.match(line)
        if m:
            out[(float(m.group(1)), m.group(2))] = tuple(float(m.group(k)) for k in (3, 4, 5))
    return out


@pytest.mark.parametrize("name", wp.NAMES)
def test_default_inputs_are_the_committed_benchmark_results(name):
    assert wp.DEFAULT_INPUTS[name].parent == RESULTS
    assert wp.DEFAULT_INPUTS[name].exists()
    assert (ROOT / wp.PRODUCERS[name]).exists()


def test_summary_reproduces_the_benchmark_table():
    rows = wp.summarise_windows(wp.load("wp_integrators"))
    table = _md_rows(RESULTS / "work_precision.md")
    assert len(table) >= 10 and len(rows) == len(table)
    for r in rows:
        err, se, stat = table[(r["P"], r["setting"])]
        tol = 0.51 * 10.0**-MD_DECIMALS
        assert r["err"] == pytest.approx(err, abs=tol), r
        assert r["err_se"] == pytest.approx(se, abs=tol), r
        assert r["stat"] == pytest.approx(stat, abs=tol), r


def test_reference_setting_error_is_the_richardson_half_difference():
    """Against the reference r = 2 f - c (fine f, coarse c, per seed) the errors are
    f - r = c - f and c - r = 2 (c - f), averaged over the seeds."""
    data = wp.load("wp_integrators")
    rows = {(r["P"], r["setting"]): r for r in wp.summarise_windows(data)}
    coarse, fine = wp.REFERENCE_PAIR
    for P in {r["P"] for r in rows.values()}:
        c = np.array([w["mean"] for w in data["windows"] if w["P"] == P and w["setting"] == coarse])
        f = np.array([w["mean"] for w in data["windows"] if w["P"] == P and w["setting"] == fine])
        assert rows[(P, fine)]["err"] == pytest.approx(float(np.mean(c - f)))
        assert rows[(P, coarse)]["err"] == pytest.approx(2.0 * float(np.mean(c - f)))


def test_missing_reference_windows_are_reported():
    data = copy.deepcopy(wp.load("wp_integrators"))
    data["windows"] = [w for w in data["windows"] if w["setting"] != wp.REFERENCE_PAIR[1]]
    with pytest.raises(ValueError, match=r"no reference windows .*euler dt=2\.5e-05"):
        wp.summarise_windows(data)


@pytest.mark.parametrize("name", wp.NAMES)
def test_renders_pdf_and_nonblank_png_from_committed_json(name, tmp_path):
    out = tmp_path / f"{name}.pdf"
    paths = wp.render(name, out)
    assert paths == [out, out.with_suffix(".png")]
    assert out.read_bytes()[:5] == b"%PDF-" and out.stat().st_size > 5000
    with style.theme():
        fig = wp.make(name)
        size = fig.get_size_inches()
        assert size[0] == pytest.approx(style.PAGE_WIDTH)
        for ax in fig.axes:
            assert ax.get_xlabel() and ax.get_xscale() == "log"
            # wp_contact: signed step-size effect and <s> itself on linear axes
            assert ax.get_yscale() == "log" or name == "wp_contact"
        plt.close(fig)
    _png_sanity(out.with_suffix(".png"), size)
    assert not list(tmp_path.glob(".*part"))  # no temporary files left


def test_integrator_figure_has_one_panel_per_P_and_a_trajectory_panel():
    data = wp.load("wp_integrators")
    n_P = len({w["P"] for w in data["windows"]})
    with style.theme():
        fig = wp.make_wp_integrators(data=data)
        titles = [ax.get_title() for ax in fig.axes]
        plt.close(fig)
    assert len(titles) == n_P + 1 and "trajectory" in titles[-1]


def test_master_figure_has_one_line_per_order():
    data = wp.load("wp_master")
    orders = {r["order"] for r in data["rows"]}
    with style.theme():
        fig = wp.make_wp_master(data=data)
        for ax in fig.axes:
            labels = [ln.get_label() for ln in ax.get_lines() if ln.get_label().startswith("order")]
            assert sorted(labels) == sorted(f"order {o}" for o in orders)
        plt.close(fig)


@pytest.mark.parametrize("name", wp.NAMES)
def test_missing_json_names_file_and_script(name, tmp_path):
    missing = tmp_path / "nope.json"
    with pytest.raises(MissingData) as err:
        wp.render(name, tmp_path / f"{name}.pdf", input=missing)
    msg = str(err.value)
    assert str(missing) in msg and f"python {wp.PRODUCERS[name]}" in msg
    assert not (tmp_path / f"{name}.pdf").exists()


def test_json_without_expected_keys_is_a_value_error(tmp_path):
    bad = tmp_path / "master.json"
    bad.write_text(json.dumps({"rows": [{"case": "powerlaw gamma2=3"}]}))
    with pytest.raises(ValueError, match=r"lacks .*'seconds'.*bench_master\.py"):
        wp.render("wp_master", tmp_path / "m.pdf", input=bad)


def test_cli_draws_with_input_override(tmp_path):
    from microdomains.cli import main

    src = tmp_path / "copy.json"
    src.write_text((RESULTS / "master.json").read_text())
    out = tmp_path / "wp_master.pdf"
    code = main(["figures", "wp_master", "--config", str(TEST_CONFIG), "--input", str(src),
                 "--out", str(out)])
    assert code == 0 and out.exists() and out.with_suffix(".png").exists()


def test_cli_missing_json_exits_2_naming_script(tmp_path, capsys):
    from microdomains.cli import main

    code = main(["figures", "wp_integrators", "--config", str(TEST_CONFIG), "--input",
                 str(tmp_path / "absent.json"), "--out", str(tmp_path / "w.pdf")])
    assert code == 2
    err = capsys.readouterr().err
    assert "absent.json" in err and "benchmarks/work_precision.py" in err


def test_cli_rejects_input_for_run_figures(tmp_path, capsys):
    from microdomains.cli import main

    code = main(["figures", "fig6", "--config", str(TEST_CONFIG), "--input", "x.json",
                 "--out", str(tmp_path / "f.pdf")])
    assert code == 2 and "--input is only for" in capsys.readouterr().err


def _contact_md(path: Path) -> dict[tuple[str, str], tuple[float, str]]:
    """(contact, setting) -> (<s>, 'dt effect <s>' cell) of contact_control.md."""
    out = {}
    for line in path.read_text().splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 12 and cells[0] in wp.CONTACT_MODELS:
            out[(cells[0], cells[1])] = (float(cells[3]), cells[4])
    return out


def test_contact_summary_reproduces_the_benchmark_table():
    rows = wp.summarise_contact(wp.load("wp_contact"))
    table = _contact_md(RESULTS / "contact_control.md")
    assert len(rows) == len(table) >= 4
    for r in rows:
        mean, eff = table[(r["contact"], r["setting"])]
        assert r["mean"] == pytest.approx(mean, abs=5e-4)
        if r["setting"] == wp.CONTACT_FINE:
            assert eff == "(ref)" and r["effect"] == 0.0
        else:
            d, se = (float(v) for v in eff.split(" ± "))
            assert r["effect"] == pytest.approx(d, abs=5e-4)
            assert r["effect_se"] == pytest.approx(se, abs=5e-4)


def test_contact_effect_is_the_seed_paired_difference_to_the_fine_step():
    def win(contact, setting, seed, mean):
        name, dt = setting.split(" dt=")
        return {"contact": contact, "setting": setting, "name": name, "dt": float(dt),
                "seed": seed, "mean": mean, "wall_per_time": 1.0,
                "large_rotation_steps": 4.0 * seed, "max_step_rotation": 0.1}

    means = {1: (3.0, 3.5), 2: (4.0, 4.1), 3: (5.0, 5.9)}  # (fine, coarse) per seed
    data = {"args": {"window": 1.5, "discard": 0.5}, "windows": [
        w for s, (f, c) in means.items()
        for w in (win("manifold", wp.CONTACT_FINE, s, f),
                  win("manifold", "euler dt=0.0001", s, c))]}
    rows = {r["setting"]: r for r in wp.summarise_contact(data)}
    d = np.array([c - f for f, c in means.values()])
    coarse = rows["euler dt=0.0001"]
    assert coarse["effect"] == pytest.approx(d.mean())
    assert coarse["effect_se"] == pytest.approx(d.std(ddof=1) / np.sqrt(3))
    assert coarse["large_rot_per_time"] == pytest.approx(8.0 / 2.0)  # mean 8 steps / 2 units
    assert rows[wp.CONTACT_FINE]["effect"] == 0.0
    data["windows"] = [w for w in data["windows"] if w["setting"] != wp.CONTACT_FINE]
    with pytest.raises(ValueError, match=r"no 'euler dt=2\.5e-05' windows for contact="):
        wp.summarise_contact(data)


def test_cli_offers_every_work_precision_figure():
    from microdomains.cli.figures import WP_NAMES

    assert WP_NAMES == wp.NAMES + wp.REPORT_NAMES


def _report(tmp_path):
    """A report.json of microdomains.criterion.assess on synthetic windows."""
    import json

    from microdomains import criterion
    from microdomains import workprecision as study

    rng = np.random.default_rng(5)
    recs = []
    for lab, bias in (("rkc1 dt=0.001", 0.0), ("rkc1 dt=0.0003", 0.0),
                      (study.DEFAULT_SETTING, 0.0), ("rkc1 dt=0.001 guards 1/0.4", 0.05)):
        for seed in (1, 2):
            for k in range(4):
                rec = {"setting": lab, "seed": seed, "rng": 1000 + k, "rejected_steps": 0,
                       "wall_per_time": 50.0 / study.setting_dt(lab) ** 0.5 * 1e-2,
                       "rhs_per_time": 1e4}
                for o in study.OBS:
                    rec[o] = 4.7 + bias + 0.01 * rng.standard_normal()
                recs.append(rec)
    res = criterion.assess(recs, 0.6, {"mean": 0.02, "amean": 0.02, "a10": 0.02})
    res["meta"] = {"P": 1.0, "a_d": 4.0, "domain": 150.0, "windows": len(recs)}
    path = tmp_path / "report.json"
    path.write_text(json.dumps(res))
    return path, res


def test_criterion_figure_draws_every_setting_with_the_bound(tmp_path):
    path, res = _report(tmp_path)
    out = tmp_path / "wp_criterion.pdf"
    assert wp.render("wp_criterion", out, input=path) == [out, out.with_suffix(".png")]
    assert out.read_bytes()[:5] == b"%PDF-"
    with style.theme():
        fig = wp.make("wp_criterion", path)
        assert len(fig.axes) == 2
        for ax, obs in zip(fig.axes, ("mean", "amean"), strict=True):
            assert ax.get_xscale() == "log" and ax.get_yscale() == "log"
            bounds = [ln.get_ydata()[0] for ln in ax.lines if ln.get_linestyle() == "--"]
            assert bounds == [pytest.approx(res["bound"][obs])]
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        assert sorted(labels) == sorted(r["setting"] for r in res["rows"])
        plt.close(fig)


def test_criterion_figure_without_a_report_says_how_to_make_it(tmp_path):
    with pytest.raises(MissingData) as err:
        wp.render("wp_criterion", tmp_path / "x.pdf", input=tmp_path / "nope.json")
    assert "snakemake" in str(err.value) and "wp_report" in str(err.value)
    assert not (tmp_path / "x.pdf").exists()
