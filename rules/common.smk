# Helpers shared by every rule file. The logic lives in microdomains.workflow (tested there).
import json
import sys
from pathlib import Path

import yaml

from microdomains import workflow as wf
from microdomains import workprecision as wpstudy

# Validate once, before any job: a bad key or value stops the run with a message naming the
# key, the value and the allowed range (microdomains.workflow.ConfigError).
CONFIG = wf.validate_config(config)
RUN = CONFIG["run"]
OUT = f"results/{RUN}"
CELLS = wf.cells(CONFIG)
# The venv's interpreter, spelled the same however snakemake was started (python, python3,
# bin/snakemake): it is a rule param, and a changed spelling would rerun every job.
PY = str(Path(sys.prefix) / "bin" / "python")
if not Path(PY).exists():
    PY = sys.executable
SRC = Path(workflow.basedir) / "src" / "microdomains"

# The resolved config (defaults filled) that every subcommand reads with --config. It is not an
# input of any job (so editing one figure's selection reruns nothing else); the parts a rule depends
# on are passed as params (watched by the params rerun trigger).
RESOLVED = f"{OUT}/config.resolved.yaml"


def _write_resolved():
    text = yaml.safe_dump(CONFIG, sort_keys=True)
    path = Path(RESOLVED)
    if not path.exists() or path.read_text() != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(text)
        tmp.replace(path)


_write_resolved()

CELL_DIR = f"{OUT}/cells/P{{P}}/ad{{a_d}}/D{{domain}}/rep{{rep}}"


def code(*patterns):
    """Source files a stage depends on; editing them reruns its jobs (mtime/input trigger).
    Figures' code is never an input of a simulation, so restyling never resimulates."""
    files = set()
    for pat in patterns:
        files.update(str(p) for p in SRC.glob(pat) if p.is_file())
    return sorted(files)


SIM_CODE = code("sim/*.py", "shapes.py", "contact.py", "_jit.py", "trajectory.py",
                "cli/simulate.py")
ANALYSIS_CODE = code("clusters.py", "stats.py", "tracking.py", "analysis.py", "shapes.py",
                     "contact.py", "_jit.py", "trajectory.py", "cli/analyse.py")
AGGREGATE_CODE = code("analysis.py", "stats.py", "cli/aggregate.py")
MASTER_CODE = code("master.py", "cli/master.py")
FIGURE_CODE = code("figures/*.py", "figures/*.mplstyle", "shapes.py", "cli/figures.py")


def cell_of(wildcards):
    """The configured cell of a job's wildcards; a path outside the config is an error."""
    cell = wf.Cell.from_wildcards(wildcards.P, wildcards.a_d, wildcards.domain, wildcards.rep)
    if cell not in CELLS:
        raise ValueError(
            f"cell {cell.key} is not part of run '{RUN}': no figure selection asks for it. "
            f"Add its P/a_d/domain/replicate to a selection under 'figures' in the config "
            f"(see config/schema.yaml), or request one of the configured cells."
        )
    return cell


def cell_path(cell, name):
    return f"{OUT}/cells/{cell.key}/{name}"


def cell_files(cells, name):
    return [cell_path(c, name) for c in cells]


def n_agents_estimate(domain, a_d):
    """Agents in a full disk: disk area / mean agent area (1.5 newborn areas)."""
    return max(1.0, 3.14159 * domain**2 / 4 / 1.5)


def cell_mem_mb(wildcards, attempt):
    n = n_agents_estimate(float(wildcards.domain), float(wildcards.a_d))
    return int(600 + 0.02 * n) * attempt


# --- simulate -------------------------------------------------------------------------------
SIM_PHYSICS = json.dumps(
    {k: CONFIG[k] for k in ("model", "integrator")}
    | {"snapshot_every": CONFIG["simulation"]["snapshot_every"]},
    sort_keys=True,
)


def sim_params(wildcards):
    spec = CELLS[cell_of(wildcards)]
    return {"t_end": wf.fmt(spec.t_end), "seed": spec.seed}



def rhs_per_time_unit():
    """Force evaluations per simulated time unit: 1/dt for fixed-step Euler/Heun (x2 for
    Heun); for RKC the measured ~6000 at D = 40, E = 1e4 scaled like sqrt(stiffness), i.e.
    (E/1e4)^(1/3) (D/40)^(1/3) (benchmarks/results/work_precision.md, stiffness.md)."""
    integ = CONFIG["integrator"]
    if integ["name"] in ("euler", "heun"):
        return (2.0 if integ["name"] == "heun" else 1.0) / integ["dt"]
    return None


def sim_runtime(wildcards, attempt):
    """Minutes: agents x force evaluations at 3x the measured 0.5 us per agent-evaluation."""
    domain = float(wildcards.domain)
    n = n_agents_estimate(domain, float(wildcards.a_d))
    per_time = rhs_per_time_unit()
    if per_time is None:
        per_time = max(1.0 / CONFIG["integrator"]["dt"],
                       6000.0 * (CONFIG["model"]["E"] / 1e4) ** (1 / 3) * (domain / 40) ** (1 / 3))
    evals = CELLS[cell_of(wildcards)].t_end * per_time
    return int(10 + 3 * 0.5e-6 * n * evals / 60) * attempt


# --- figures --------------------------------------------------------------------------------
FIGURES = [f for f in ("fig1", "fig2", "fig3", "fig4", "fig5", "fig6", "supp4", "supp5")
           if f in CONFIG["figures"]]
TRAJ_SELECTIONS = {  # figure -> selections whose trajectories (snapshots) it draws
    "fig1": ["early"],
    "fig2": ["snapshots", "tracking"],
    "supp4": ["mosaic"],
}
MOVIE_CELLS = wf.figure_cells(CONFIG, "movies") if "movies" in CONFIG["figures"] else []


def figure_inputs(wildcards):
    fig = wildcards.figure
    inputs = {"code": FIGURE_CODE}
    if fig == "fig6":
        inputs["master"] = f"{OUT}/master/master.nc"
        return inputs
    if fig in ("fig2", "fig3", "fig4", "fig5"):
        inputs["grid"] = f"{OUT}/grid.nc"
    if fig in ("fig4", "fig5"):
        inputs["tables"] = [f"{OUT}/tables/fits.csv", f"{OUT}/tables/phase.csv"]
    sels = [s for s in TRAJ_SELECTIONS.get(fig, []) if s in CONFIG["figures"][fig]]
    if sels:
        cells = sorted({c for s in sels for c in wf.figure_cells(CONFIG, fig, s)})
        inputs["traj"] = cell_files(cells, "traj.nc")
    if fig == "fig3" and "transient" in CONFIG["figures"]["fig3"]:
        # panel B reads the frame-resolved counts, which only the per-cell file holds
        inputs["stats"] = cell_files(wf.figure_cells(CONFIG, "fig3", "transient"), "stats.nc")
    if fig == "supp5":
        inputs["sweep"] = cell_files(wf.figure_cells(CONFIG, "supp5"), "tolerance.nc")
    return inputs


def movie_files():
    return [f"{OUT}/movies/P{wf.fmt(c.P)}_ad{wf.fmt(c.a_d)}_D{wf.fmt(c.domain)}_rep{c.rep}.gif"
            for c in MOVIE_CELLS]


BENCHMARK_FIGURES = {
    "wp_integrators": f"{workflow.basedir}/benchmarks/results/work_precision.json",
    "wp_master": f"{workflow.basedir}/benchmarks/results/master.json",
    "wp_contact": f"{workflow.basedir}/benchmarks/results/contact_control.json",
}
BENCHMARK_TABLES = sorted(str(p) for p in (Path(workflow.basedir) / "benchmarks" / "results")
                          .glob("*.md"))


# --- work-precision study (rules/workprecision.smk) --------------------------------------
WP = CONFIG.get("work_precision")
WP_DIR = f"{OUT}/work_precision"
WP_CODE = code("sim/*.py", "shapes.py", "contact.py", "_jit.py", "clusters.py", "stats.py",
               "workprecision.py", "cli/workprecision.py")
# what a scene / a window depends on (params: a change reruns them)
WP_SCENE = ({k: wf.fmt(WP[k]) for k in ("P", "a_d", "domain", "E")} if WP else {})
WP_WINDOW = ({k: wf.fmt(WP[k]) for k in ("discard", "window", "every")} if WP else {})
WP_SE_CELL = (f"--se-cell '{json.dumps(WP['se_cell'], sort_keys=True)}'"
              if WP and WP.get("se_cell") else "")
WP_LABELS = {wpstudy.setting_slug(x): x for x in (WP["settings"] if WP else [])}


def wp_label(slug):
    if slug not in WP_LABELS:
        raise ValueError(f"work-precision setting {slug!r} is not in work_precision.settings "
                         f"of run '{RUN}' (configured: {sorted(WP_LABELS.values())})")
    return WP_LABELS[slug]


def wp_window_files():
    if not WP:
        return []
    return [f"{WP_DIR}/windows/{slug}/seed{s}_rng{wpstudy.RNG_OFFSET + k}.json"
            for slug in WP_LABELS for s in range(1, WP["scenes"] + 1)
            for k in range(WP["noise"])]


def wp_mem_mb(wildcards, attempt):
    return int(800 + 0.05 * n_agents_estimate(WP["domain"], WP["a_d"])) * attempt


def _wp_minutes(evals, threads):
    """Minutes at 3x the measured 0.5 us per agent-evaluation on one thread."""
    n = n_agents_estimate(WP["domain"], WP["a_d"])
    return int(10 + 3 * 0.5e-6 * n * evals / 60 / threads)


def wp_scene_runtime(wildcards, attempt):
    """Growth to the full disk: like a cell of scene_time() time units at the default step."""
    per_time = 6000.0 * (WP["E"] / 1e4) ** (1 / 3) * (WP["domain"] / 40) ** (1 / 3)
    return _wp_minutes(wpstudy.scene_time(WP["domain"]) * per_time,
                       WP["scene_threads"]) * attempt


def wp_window_runtime(wildcards, attempt):
    """A window at its step: rkc1 evaluations per time unit grow like dt^(-1/2) below 1e-3
    (measured 30 000 at dt = 1e-3 and 60 000 at 1e-4, D = 150), here taken as that bound."""
    dt = wpstudy.setting_dt(wp_label(wildcards.setting))
    per_time = (6000.0 * (WP["E"] / 1e4) ** (1 / 3) * (WP["domain"] / 40) ** (1 / 3)
                * max(1.0, (1e-3 / dt) ** 0.5))
    return _wp_minutes((WP["discard"] + WP["window"]) * per_time, WP["threads"]) * attempt


def all_targets():
    wp = [f"{WP_DIR}/report.md", f"{OUT}/figures/wp_criterion.pdf"] if WP else []
    return wp + ([f"{OUT}/figures/{f}.pdf" for f in FIGURES] + movie_files()
            + [f"{OUT}/tables/fits.csv", f"{OUT}/tables/phase.csv",
               f"{OUT}/benchmarks/tables.html"]
            + [f"{OUT}/figures/{f}.pdf" for f in BENCHMARK_FIGURES])
