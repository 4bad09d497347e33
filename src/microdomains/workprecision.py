"""The work-precision study of the integrators as independent jobs: scenes and observable
windows (their statistics: :mod:`microdomains.criterion`).

Contract
--------
- A *scene* is a full disk grown from one founder by the production protocol
  (:func:`grow_scene`: the package's default integrator, step and guards). :func:`save_scene`
  writes it as one npz (the :class:`~microdomains.sim.state.State` arrays and a ``meta`` JSON
  entry: scene parameters, seed, time, code version), atomically; :func:`load_scene` reads it
  back and refuses a file without that entry.
- A *setting* is a label of :data:`SETTINGS`: an integrator name, its Params fields and the
  integrator class attributes it overrides (step guards, damping, spectral method).
- :func:`window` runs one setting from one scene, the division noise seeded by
  ``scene seed + rng``: ``discard`` time units, then ``length`` time units with a snapshot every
  ``every``. It returns a JSON-able record: the observables <s>, <s>_A and A10 of the pooled
  snapshots and per frame, the pooled p(s) counts, cost and step statistics, and provenance.
  Same scene, setting and rng give the same record (wall times aside) for any thread count.
- The statistics of the windows (the dt -> 0 fit, the criterion) are
  :mod:`microdomains.criterion`; this module is what a window job runs, so the cluster
  study's windows depend on it and on the simulator only.

Everything is deterministic and serial in Python; the cost is in the simulation (numba).
``benchmarks/work_precision_d150.py`` runs the same windows in one process on this machine;
``rules/workprecision.smk`` runs them as one job each (on a cluster through the SLURM profile).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .provenance import atomic_path, code_version
from .stats import histogram_sizes, log_bin_edges

if TYPE_CHECKING:  # the simulator (numba) is imported where it runs: the workflow reads the
    from .sim.state import State  # labels and slugs of this module when it parses the config

#: neighbour-list skin of the study's runs, in units of w
SKIN_OVER_W = 0.4
#: step guards and damping of the points of the dt -> 0 fit (the defaults before
#: 2026-12-15): a rerun reproduces the published fit; the fit's dt -> 0 reference does not
#: depend on them
GUARDS_FIT = {"rotation_guard": 0.5, "displacement_guard_over_w": 0.2, "damping": 0.05}
#: the package's step guards and damping (tests check them against the integrator)
GUARDS_DEFAULT = {"rotation_guard": 0.5, "displacement_guard_over_w": 0.4, "damping": 1.0}
#: (label, integrator, Params fields, integrator class-attribute overrides or None); the
#: comments say why each is in the study (numbers: benchmarks/results/work_precision_d150.md)
SETTINGS = [
    ("rkc1 dt=0.003", "rkc1", {"dt": 3e-3}, GUARDS_FIT),
    ("rkc1 dt=0.001", "rkc1", {"dt": 1e-3}, GUARDS_FIT),
    ("rkc1 dt=0.001 gershgorin", "rkc1", {"dt": 1e-3},
     {**GUARDS_FIT, "RHO_METHOD": "gershgorin"}),
    # looser step guards: at D = 150 most rejections are newborn daughters turning > 0.5 rad
    # or moving > 0.2 w in one step (the rigid parent's torque balance is gone)
    ("rkc1 dt=0.001 guards 1/0.4", "rkc1", {"dt": 1e-3},
     {"rotation_guard": 1.0, "displacement_guard_over_w": 0.4, "damping": 0.05}),
    # only the displacement guard loosened: it made all but ~10 % of the rejections above
    ("rkc1 dt=0.001 guards 0.5/0.4", "rkc1", {"dt": 1e-3},
     {"rotation_guard": 0.5, "displacement_guard_over_w": 0.4, "damping": 0.05}),
    # ... and the stiff modes damped (eps = 1): newborns relax instead of ringing
    ("rkc1 dt=0.001 guards 0.5/0.4 damping 1", "rkc1", {"dt": 1e-3}, GUARDS_DEFAULT),
    ("rkc1 dt=0.001 guards 0.5/0.4 damping 0.5", "rkc1", {"dt": 1e-3},
     {"rotation_guard": 0.5, "displacement_guard_over_w": 0.4, "damping": 0.5}),
    # the default with a smaller margin on the spectral estimate (1.05 instead of 1.2: ~6 %
    # fewer stages), and also refreshed half as often (the estimate is ~2 % of a step)
    ("rkc1 dt=0.001 guards 0.5/0.4 damping 1 safety 1.05", "rkc1", {"dt": 1e-3},
     {**GUARDS_DEFAULT, "RHO_SAFETY": 1.05}),
    ("rkc1 dt=0.001 guards 0.5/0.4 damping 1 safety 1.05 refresh 20", "rkc1", {"dt": 1e-3},
     {**GUARDS_DEFAULT, "RHO_SAFETY": 1.05, "RHO_REFRESH_STEPS": 20}),
    # the default's guards and damping at twice the step: measured biased and rejected
    ("rkc1 dt=0.002 guards 0.5/0.4 damping 1", "rkc1", {"dt": 2e-3}, GUARDS_DEFAULT),
    ("rkc1 dt=0.0003", "rkc1", {"dt": 3e-4}, GUARDS_FIT),
]
#: the two smallest steps of the fit (its dt -> 0 end)
REFERENCE = [("rkc1 dt=0.0002", "rkc1", {"dt": 2e-4}, GUARDS_FIT),
             ("rkc1 dt=0.0001", "rkc1", {"dt": 1e-4}, GUARDS_FIT)]
#: the setting the package defaults reproduce (schema dt, integrators.py guards; tested)
DEFAULT_SETTING = "rkc1 dt=0.001 guards 0.5/0.4 damping 1"
#: labels with these words are variants of a setting, not points of the dt -> 0 fit
VARIANT_TAGS = ("gershgorin", "guards")
#: the division noise of a window from scene ``seed`` is seeded with seed + rng; rng starts
#: at this offset (more offsets = more windows from the same scene)
RNG_OFFSET = 1000
#: clusters larger than this (in newborn areas) count in the A10 observable
A10_SIZE = 10.0
#: the observables of a window
OBS = ("mean", "amean", "a10")
#: p(s) histogram of a window: log bins
BINS_PER_DECADE = 10
S_MAX = 1e5
SCENE_FORMAT = "microdomains-scene-1"


def setting(label: str) -> tuple:
    """The setting tuple of ``label`` (``ValueError`` naming the known labels otherwise)."""
    for s in SETTINGS + REFERENCE:
        if s[0] == label:
            return s
    raise ValueError(f"unknown work-precision setting {label!r}; known: "
                     f"{[s[0] for s in SETTINGS + REFERENCE]}")


def is_variant(label: str) -> bool:
    """True for a setting that is compared with the fit, not a point of it."""
    return any(tag in label for tag in VARIANT_TAGS)


def setting_dt(label: str) -> float:
    return float(label.split("dt=")[1].split()[0])


def setting_slug(label: str) -> str:
    """A file-name form of a label (``rkc1 dt=0.001 guards 0.5/0.4`` ->
    ``rkc1_dt0.001_guards0.5-0.4``); one-to-one over :data:`SETTINGS` (tested)."""
    return (label.replace(" dt=", "_dt").replace(" guards ", "_guards")
            .replace(" damping ", "_damping").replace(" ", "_").replace("/", "-"))


def check_settings(labels: list[str]) -> list[str]:
    """``labels`` if every one is a known setting and the dt -> 0 fit gets two steps;
    ``ValueError`` naming the problem and the known labels otherwise."""
    known = [s[0] for s in SETTINGS + REFERENCE]
    bad = [x for x in labels if x not in known]
    if bad:
        raise ValueError(f"unknown work-precision setting(s) {bad}; known: {known}")
    if len(set(labels)) != len(labels):
        raise ValueError(f"work-precision settings listed twice: {labels}")
    steps = {setting_dt(x) for x in labels if not is_variant(x)}
    if len(steps) < 2:
        raise ValueError(f"the settings {labels} give the dt -> 0 fit {len(steps)} step(s); "
                         "it needs two or more settings without 'guards'/'gershgorin', e.g. "
                         "'rkc1 dt=0.0003' and 'rkc1 dt=0.0001'")
    return labels


# --- scenes ---------------------------------------------------------------------------------
def scene_time(domain: float) -> float:
    """When a colony grown from one founder fills the disk, plus 1.5 growth times:
    ln(N_full) + 1.5 with N_full = disk area / 1.5 newborn areas."""
    return math.log(math.pi * domain**2 / 4 / 1.5) + 1.5


def grow_scene(P: float, a_d: float, domain: float, E: float, seed: int, t: float,
               progress: bool = False) -> State:
    """A colony grown from one founder to time ``t`` with the package's default integrator
    (tombstones dropped; ``state.t = t``). ``progress``: a bar on stderr."""
    from .sim import Params
    from .sim.run import _Run

    p = Params(P=P, a_d=a_d, domain=domain, E=E, seed=seed)
    run = _Run(p, SKIN_OVER_W * p.width)
    run.found()
    run.system.refresh()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=t, unit="t", desc=f"scene P={P:g} D={domain:g} seed={seed}")
    try:
        tt = run.advance(0.0, t, bar=bar, wall0=time.perf_counter())
    finally:
        if bar is not None:
            bar.close()
    run.state.compact()
    run.state.t = tt
    return run.state


def scene_digest(state: State) -> str:
    """A short content hash of a state (all fields, in a fixed order): windows carry it, so
    windows from two different scenes with the same seed are never pooled."""
    import hashlib

    h = hashlib.sha256()
    for key, arr in sorted(state.to_arrays().items()):
        h.update(key.encode())
        h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()[:16]


def save_scene(state: State, path: str | Path, meta: dict) -> Path:
    """Write ``state`` and ``meta`` (P, a_d, domain, E, seed, ...) to one npz, atomically
    (``meta`` gains the format, the code version and :func:`scene_digest`)."""
    arrays = state.to_arrays()
    info = {"format": SCENE_FORMAT, "code_version": code_version(),
            "digest": scene_digest(state), **meta}
    arrays["meta"] = np.array(json.dumps(info, sort_keys=True))
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
    return Path(path)


def load_scene(path: str | Path) -> tuple[State, dict]:
    """``(state, meta)`` of a scene file written by :func:`save_scene`."""
    from .sim.state import State

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"scene {str(path)!r} not found; make it with "
                                "`python -m microdomains workprecision scene ...`")
    with np.load(path) as z:
        if "meta" not in z.files:
            raise ValueError(f"{path} has no 'meta' entry: not a scene of save_scene "
                             "(benchmark scenes: pass their parameters with --P/--domain/--E/"
                             "--scene-seed)")
        meta = json.loads(str(z["meta"]))
        state = State.from_arrays({k: z[k] for k in z.files if k != "meta"})
    if meta.get("format") != SCENE_FORMAT:
        raise ValueError(f"{path}: scene format {meta.get('format')!r}, expected {SCENE_FORMAT!r}")
    return state, meta


def load_state(path: str | Path) -> State:
    """The state of a scene file, with or without a ``meta`` entry (benchmark scenes)."""
    from .sim.state import State

    with np.load(path) as z:
        return State.from_arrays({k: z[k] for k in z.files if k != "meta"})


# --- windows --------------------------------------------------------------------------------
def copy_state(state: State) -> State:
    from .sim.state import State

    return State.from_arrays(state.to_arrays())


def make_run(P: float, a_d: float, domain: float, E: float, seed: int, scene: State,
             name: str, kw: dict, overrides: dict | None, rng: int = RNG_OFFSET):
    """``(params, run)`` continuing a copy of ``scene`` with integrator ``name`` (Params
    fields ``kw``, class attributes ``overrides``), division noise seeded by seed + rng."""
    from .sim import Params
    from .sim.run import _Run

    p = Params(P=P, a_d=a_d, domain=domain, E=E, seed=seed + rng, integrator=name, **kw)
    run = _Run.from_state(p, copy_state(scene), SKIN_OVER_W * p.width)
    for attr, value in (overrides or {}).items():
        if not hasattr(run.integrator, attr):
            raise ValueError(f"{name} has no attribute {attr!r} to override")
        setattr(run.integrator, attr, value)
    return p, run


def cluster_sizes(P: float, w: float, state: State) -> np.ndarray:
    """Microdomain sizes (newborn areas) of the state at the default tolerance."""
    from .clusters import DEFAULT_TOLERANCE, find_clusters

    f = state.frame()
    return find_clusters(f["x"], f["y"], f["theta"], f["length"], P=P, width=w, ids=f["id"],
                         tolerance=DEFAULT_TOLERANCE).size


def observables(sizes: np.ndarray) -> dict:
    """<s> (number mean), <s>_A (area-weighted mean) and A10 (area fraction in s > 10)."""
    total = float(sizes.sum())
    return {"mean": float(sizes.mean()), "amean": float((sizes**2).sum() / total),
            "a10": float(sizes[sizes > A10_SIZE].sum() / total)}


def window(P: float, a_d: float, domain: float, E: float, seed: int, scene: State,
           label: str, discard: float, length: float, every: float,
           rng: int = RNG_OFFSET, edges: np.ndarray | None = None,
           progress: bool = False) -> dict:
    """One observable window (see the module docstring); ``edges`` default: log bins;
    ``progress``: a bar on stderr (simulated time of the window, N)."""
    if not (discard >= 0 and length > 0 and 0 < every <= length):
        raise ValueError(f"window needs discard >= 0, length > 0 and 0 < every <= length; "
                         f"got discard={discard}, length={length}, every={every}")
    if edges is None:
        edges = log_bin_edges(BINS_PER_DECADE, S_MAX)
    lab, name, kw, overrides = setting(label)
    p, run = make_run(P, a_d, domain, E, seed, scene, name, kw, overrides, rng)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=discard + length, unit="t", desc=f"window {lab} rng {rng}")
    try:
        t = run.advance(scene.t, scene.t + discard)
        frames = []
        w0 = time.perf_counter()
        ev0 = run.integrator.stats()["rhs_evals"]
        t_end = t + length
        while t < t_end - 1e-9:
            if bar is not None:
                bar.set_postfix(N=run.state.n_alive, refresh=False)
                bar.update(t - scene.t - bar.n)
            t = run.advance(t, min(t + every, t_end))
            frames.append(cluster_sizes(P, p.width, run.state))
        wall = time.perf_counter() - w0
    finally:
        if bar is not None:
            bar.close()
    st = run.integrator.stats()
    sizes = np.concatenate(frames)
    counts, _, _ = histogram_sizes(sizes, edges)
    per_frame = [observables(f) for f in frames]
    return {"setting": lab, "seed": seed, "rng": rng, "scene_digest": scene_digest(scene),
            "N": int(run.state.n_alive),
            "wall_per_time": wall / length,
            "rhs_per_time": (st["rhs_evals"] - ev0) / length,
            "rejected_steps": st["rejected_steps"], "max_step_rotation": st["max_step_rotation"],
            "large_rotation_steps": st["large_rotation_steps"], "steps": st["steps"],
            "stages_max": st.get("stages_max", 1.0),
            **observables(sizes), "counts": counts.tolist(),
            "frames": {k: [f[k] for f in per_frame] for k in OBS}}
