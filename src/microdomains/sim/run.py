"""The simulation driver: events between steps, snapshots, checkpoints, output.

Contract
--------
:func:`simulate` runs one cell of ``shared/MODEL.md`` from a single founder agent at the
origin (random orientation, growth rate drawn at birth) to ``t_end``:

- between integrator steps of length h (events, in this order): growth ``L <- L exp(g h)``
  (exact for the imposed law dL/dt = g L), removal of agents whose centre has ``r >= D/2``,
  division of agents with ``L >= L_d`` (in id order; daughters ``L/2`` at ``r -+ (L/4) u``,
  angles ``theta + eta``, eta ~ N(0, sigma_theta^2), new growth rates, birth time = now);
- snapshots at ``t = 0, Δ, 2Δ, ... <= t_end`` (plus ``t_end`` if off the grid), each with the
  per-agent max overlap; at every snapshot the neighbour list is rebuilt and the agents are
  sorted by cell, so the run after a snapshot depends only on the state at the snapshot;
- randomness: one numpy ``Generator(PCG64(seed))``; per division (parents in id order) two
  growth rates, then two angle noises are drawn (vectorised over the parents of one event);
- checkpoints (at the first snapshot after ``checkpoint_minutes`` of wall time, atomically)
  hold state, RNG state, integrator state, counters and the frames so far. A rerun with the
  same arguments resumes from it and produces bit-identical frames; a checkpoint made with
  other parameters is refused (``ValueError``). The checkpoint is removed once the output is
  written.
- same seed and parameters -> identical frames, for any number of threads.
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .._jit import njit
from ..provenance import atomic_path, check_writable, code_version
from .integrators import make_integrator
from .neighbours import DEFAULT_SKIN_OVER_W
from .params import Params
from .state import State
from .system import System

#: frame variables kept in checkpoints (all of trajectory.AGENT_VARS)
_FRAME_VARS = ("x", "y", "theta", "length", "id", "parent_id", "birth_time", "growth_rate",
               "overlap")
#: snapshot times within this fraction of Δ of t_end are taken as t_end (round-off of t_end/Δ)
GRID_RTOL = 1e-9
#: progress bar update interval in steps
_PROGRESS_EVERY = 200
CHECKPOINT_FORMAT = "microdomains-checkpoint-1"


class SimulationInterrupted(RuntimeError):
    """Raised by the ``stop_after_checkpoints`` test hook after writing that many checkpoints."""


@njit
def _grow_and_flag(length, growth_rate, x, y, alive, h, l_div, r2_out):
    """Growth over h, removal flags; returns (n_dividing, n_removed). Removed agents get
    ``alive = 0`` and do not divide."""
    n_div = 0
    n_out = 0
    for i in range(len(length)):
        if alive[i]:
            length[i] *= np.exp(growth_rate[i] * h)
            if x[i] * x[i] + y[i] * y[i] >= r2_out:
                alive[i] = 0
                n_out += 1
            elif length[i] >= l_div:
                n_div += 1
    return n_div, n_out


@njit
def _dividing_slots(alive, length, ident, l_div):
    """Slots of the alive agents with ``length >= l_div``, in increasing id order."""
    m = 0
    for i in range(len(length)):
        if alive[i] and length[i] >= l_div:
            m += 1
    idx = np.empty(m, np.int64)
    m = 0
    for i in range(len(length)):
        if alive[i] and length[i] >= l_div:
            idx[m] = i
            m += 1
    keys = np.empty(m, np.int64)
    for k in range(m):
        keys[k] = ident[idx[k]]
    return idx[np.argsort(keys, kind="mergesort")]


@njit
def _split(parents, children, g, eta, t, first_id, x, y, theta, length, growth_rate,
           birth_time, ident, parent_id, alive):
    """Divide agent ``parents[k]`` into itself and the new slot ``children[k]``: daughters
    of length L/2 at r -+ (L/4) u, angles theta + eta[k], growth rates g[k], birth time t,
    ids first_id + 2k (the parent's slot) and first_id + 2k + 1 (the new slot), both with
    the parent's id as parent id."""
    for k in range(len(parents)):
        i = parents[k]
        c = children[k]
        half = 0.5 * length[i]
        th = theta[i]
        qx = 0.25 * length[i] * math.cos(th)
        qy = 0.25 * length[i] * math.sin(th)
        cx = x[i]
        cy = y[i]
        parent = ident[i]
        x[c] = cx + qx
        y[c] = cy + qy
        theta[c] = th + eta[k, 1]
        length[c] = half
        growth_rate[c] = g[k, 1]
        birth_time[c] = t
        ident[c] = first_id + 2 * k + 1
        parent_id[c] = parent
        alive[c] = 1
        x[i] = cx - qx
        y[i] = cy - qy
        theta[i] = th + eta[k, 0]
        length[i] = half
        growth_rate[i] = g[k, 0]
        birth_time[i] = t
        ident[i] = first_id + 2 * k
        parent_id[i] = parent


def snapshot_times(t_end: float, every: float) -> np.ndarray:
    """0, Δ, 2Δ, ... <= t_end, plus t_end when it is off the grid; (n_frames,)."""
    k = math.floor(t_end / every * (1 + GRID_RTOL))
    times = np.arange(k + 1, dtype=np.float64) * every
    if t_end - times[-1] > GRID_RTOL * every:
        times = np.append(times, t_end)
    return times


class _Run:
    """Mutable run state: everything a checkpoint must restore."""

    def __init__(self, params: Params, skin: float):
        self.params = params
        self.skin = skin
        self.state = State()
        self.rng = np.random.Generator(np.random.PCG64(params.seed))
        self.integrator = make_integrator(params)
        self.system = System(params, self.state, skin)
        self.times: list[float] = []
        self.frames: list[dict] = []
        self.counters = {"divisions": 0, "removals": 0, "wall_time_s": 0.0, "resumes": 0,
                         "neighbour_builds": 0, "max_overlap": 0.0}
        #: the code this process runs, taken when the run starts: a commit or an edit made
        #: while a long run is going must not be recorded as the code that produced it
        self.code_version = code_version()
        #: code versions of the processes that wrote the checkpoints this run resumed from
        self.earlier_code_versions: list[str] = []

    # ---- founder and events -------------------------------------------------------------
    def found(self) -> None:
        p = self.params
        theta = self.rng.uniform(0.0, 2.0 * np.pi)
        g = self.rng.uniform(1.0 - p.sigma_g, 1.0 + p.sigma_g)
        self.state.add_agents(x=np.zeros(1), y=np.zeros(1), theta=np.array([theta]),
                              length=np.array([p.newborn_length]), growth_rate=np.array([g]),
                              birth_time=np.zeros(1), id=np.zeros(1, np.int64),
                              parent_id=np.full(1, -1, np.int64))
        self.state.next_id = 1

    def events(self, h: float, t_new: float) -> None:
        s = self.state
        p = self.params
        n_div, n_out = _grow_and_flag(s.length, s.growth_rate, s.x, s.y, s.alive, h,
                                      p.division_length, 0.25 * p.domain * p.domain)
        self.counters["removals"] += int(n_out)
        if n_div:
            self.divide(t_new)

    def divide(self, t: float) -> None:
        """Divide every alive agent with ``L >= L_d`` (parents in id order; see the module
        docstring). The random draws are numpy's (vectorised over the parents, in the order
        the module docstring fixes); the bookkeeping is one serial kernel pass
        (:func:`_split`): with ~30 numpy calls per division event the events took 6-10 % of
        a one-thread step at N ~ 10^3 (bench_sim.py step shares at fd67b9b), now 2-4 %."""
        s = self.state
        p = self.params
        nl = self.system.nlist
        idx = _dividing_slots(s.alive, s.length, s.id, p.division_length)
        if not nl.can_divide(idx):
            self.system.refresh()
            idx = _dividing_slots(s.alive, s.length, s.id, p.division_length)
        m = len(idx)
        g = self.rng.uniform(1.0 - p.sigma_g, 1.0 + p.sigma_g, size=(m, 2))
        eta = self.rng.normal(0.0, p.sigma_theta, size=(m, 2))
        first_id = s.next_id
        s.next_id += 2 * m
        children = s.append(m)
        _split(idx, children, g, eta, float(t), first_id, s.x, s.y, s.theta, s.length,
               s.growth_rate, s.birth_time, s.id, s.parent_id, s.alive)
        nl.add_twins(idx, children)
        self.counters["divisions"] += m

    # ---- stepping -----------------------------------------------------------------------
    def advance(self, t: float, t_stop: float, max_steps: int | None = None, bar=None,
                wall0: float = 0.0, steps0: float = 0.0) -> float:
        """Steps + events from ``t`` until ``t_stop`` (or ``max_steps`` steps); returns t."""
        integ = self.integrator
        n = 0
        while t < t_stop and (max_steps is None or n < max_steps):
            self.system.prepare()
            t_new = integ.step(self.system, t, t_stop)
            self.events(t_new - t, t_new)
            t = t_new
            n += 1
            if bar is not None and n % _PROGRESS_EVERY == 0:
                el = max(time.perf_counter() - wall0, 1e-9)
                bar.set_postfix(N=self.state.n_alive,
                                steps_s=f"{(integ.stats()['steps'] - steps0) / el:.0f}",
                                refresh=False)
                bar.update(t - bar.n)
        self.state.t = t
        return t

    @classmethod
    def from_state(cls, params: Params, state: State, skin: float) -> _Run:
        """A run continuing from a given state (benchmarks, calibration, restored scenes);
        the RNG is seeded from ``params.seed``."""
        run = cls(params, skin)
        run.state = state
        run.system = System(params, state, skin)
        run.system.refresh()
        return run

    # ---- snapshots ----------------------------------------------------------------------
    def snapshot(self, t: float) -> None:
        self.system.refresh()
        _, _, _, ov = self.system.rhs()
        f = self.state.frame()
        f["overlap"] = ov[f.pop("_index")].copy()
        if len(f["overlap"]):
            self.counters["max_overlap"] = max(self.counters["max_overlap"],
                                               float(f["overlap"].max()))
        self.times.append(float(t))
        self.frames.append(f)

    # ---- checkpoints --------------------------------------------------------------------
    def meta(self, t_end: float, snapshot_every: float) -> dict:
        return {"params": self.params.to_dict(), "snapshot_every": snapshot_every,
                "skin": self.skin, "t_end": t_end}

    def save(self, path: Path, meta: dict) -> None:
        arrays = self.state.to_arrays()
        counts = np.array([len(f["x"]) for f in self.frames], dtype=np.int64)
        for k in _FRAME_VARS:
            parts = [f[k] for f in self.frames]
            arrays[f"frame_{k}"] = np.concatenate(parts) if parts else np.zeros(0)
        arrays["frame_counts"] = counts
        arrays["frame_times"] = np.asarray(self.times, dtype=np.float64)
        info = {
            "format": CHECKPOINT_FORMAT,
            "meta": meta,
            "rng": self.rng.bit_generator.state,
            "integrator": self.integrator.get_state(),
            "counters": {**self.counters,
                         "neighbour_builds": self.counters["neighbour_builds"]
                         + self.system.nlist.n_builds,
                         "rhs_calls": self.system.n_rhs},
            "code_version": self.code_version,
            "earlier_code_versions": self.earlier_code_versions,
        }
        arrays["info"] = np.frombuffer(json.dumps(info).encode(), dtype=np.uint8)
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    def load(self, path: Path, meta: dict) -> None:
        try:
            with np.load(path) as z:
                arrays = {k: z[k] for k in z.files}
            info = json.loads(arrays["info"].tobytes().decode())
        except Exception as exc:  # zipfile/pickle/json errors of a damaged file
            raise ValueError(
                f"checkpoint {str(path)!r} is unreadable ({type(exc).__name__}: {exc}); "
                "delete it to start afresh"
            ) from exc
        if info.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"{str(path)!r} is not a simulation checkpoint; delete it")
        old = info["meta"]
        diff = {k: (old["params"].get(k), v) for k, v in meta["params"].items()
                if old["params"].get(k) != v}
        for k in ("snapshot_every", "skin"):
            if old.get(k) != meta[k]:
                diff[k] = (old.get(k), meta[k])
        if diff:
            text = ", ".join(f"{k}: checkpoint {a!r} != requested {b!r}"
                             for k, (a, b) in diff.items())
            raise ValueError(
                f"checkpoint {str(path)!r} was made with different parameters ({text}); "
                "rerun with the original parameters or delete the checkpoint to start afresh"
            )
        times = arrays["frame_times"]
        if len(times) and times[-1] > meta["t_end"] * (1 + GRID_RTOL) + 1e-12:
            raise ValueError(
                f"checkpoint {str(path)!r} is at t={times[-1]} beyond t_end={meta['t_end']}; "
                "delete it or ask for a longer t_end"
            )
        self.state = State.from_arrays(arrays)
        self.system = System(self.params, self.state, self.skin)
        self.rng.bit_generator.state = info["rng"]
        self.integrator.set_state(info["integrator"])
        counters = dict(info["counters"])
        self.system.n_rhs = int(counters.pop("rhs_calls"))
        self.counters.update(counters)
        self.counters["resumes"] += 1
        before = [*info.get("earlier_code_versions", []), info.get("code_version", "unknown")]
        self.earlier_code_versions = [v for i, v in enumerate(before)
                                      if v != self.code_version and v not in before[:i]]
        offs = np.concatenate([[0], np.cumsum(arrays["frame_counts"])])
        self.times = [float(t) for t in times]
        self.frames = [
            {k: arrays[f"frame_{k}"][offs[i]:offs[i + 1]] for k in _FRAME_VARS}
            for i in range(len(times))
        ]
        self.system.refresh()  # same list as the uninterrupted run built at this snapshot
        self.system.nlist.n_builds = 0  # that build is already counted in the checkpoint

    # ---- output -------------------------------------------------------------------------
    def attrs(self, t_end: float, snapshot_every: float, threads: int) -> dict:
        p = self.params
        a = {k: v for k, v in p.to_dict().items()}
        a.update(width=p.width, division_length=p.division_length,
                 newborn_length=p.newborn_length, t_end=float(t_end),
                 snapshot_every=float(snapshot_every), neighbour_skin=self.skin,
                 rng="numpy PCG64", threads=int(threads), code_version=self.code_version,
                 omp_wait_policy=os.environ.get("OMP_WAIT_POLICY") or "default")
        if self.earlier_code_versions:  # resumed from checkpoints of other code
            a["earlier_code_versions"] = " ".join(self.earlier_code_versions)
        for k, v in self.integrator.stats().items():
            a[f"integrator_{k}"] = float(v) if math.isfinite(v) else -1.0
        c = dict(self.counters)
        c["neighbour_builds"] += self.system.nlist.n_builds
        a.update({f"n_{k}" if k in ("divisions", "removals", "resumes") else k: v
                  for k, v in c.items()})
        a["rhs_calls"] = self.system.n_rhs
        return a


def simulate(
    params: Params,
    t_end: float,
    snapshot_every: float = 0.5,
    out: str | os.PathLike | None = None,
    *,
    checkpoint: str | os.PathLike | None = None,
    checkpoint_minutes: float = 5.0,
    threads: int | None = None,
    progress: bool = False,
    skin: float | None = None,
    stop_after_checkpoints: int | None = None,
):
    """Simulate one cell and return its trajectory as an ``xarray.Dataset``.

    Parameters
    ----------
    params : model and integrator parameters (validated)
    t_end : simulated time >= 0 (growth times)
    snapshot_every : snapshot interval Δ > 0
    out : trajectory file (netCDF, :mod:`microdomains.trajectory` format); checked for
        writability before any work. ``None``: nothing is written.
    checkpoint : checkpoint file (default ``<out>.ckpt`` when ``out`` is given, else none);
        resumed from if it exists, removed when ``out`` has been written.
    checkpoint_minutes : wall-clock minutes between checkpoints (> 0), written at snapshots
    threads : numba threads (None: leave as is)
    progress : show a tqdm bar on stderr (simulated time, N, steps/s)
    skin : neighbour-list skin (default ``DEFAULT_SKIN_OVER_W * w``)
    stop_after_checkpoints : test hook, raise :class:`SimulationInterrupted` after writing
        this many checkpoints

    Returns
    -------
    xarray.Dataset in the trajectory format (ragged ``agent`` dimension, ``count`` per frame).
    """
    import xarray as xr
    from tqdm import tqdm

    if not isinstance(params, Params):
        raise ValueError(f"params must be a microdomains.sim.Params, got {type(params).__name__}")
    t_end = _number("t_end", t_end, lambda v: v >= 0, "t_end >= 0")
    snapshot_every = _number("snapshot_every", snapshot_every, lambda v: v > 0,
                             "snapshot_every > 0")
    checkpoint_minutes = _number("checkpoint_minutes", checkpoint_minutes, lambda v: v > 0,
                                 "checkpoint_minutes > 0")
    skin = params.width * DEFAULT_SKIN_OVER_W if skin is None else _number(
        "skin", skin, lambda v: v >= 0, "skin >= 0")
    if threads is not None:
        import numba

        if isinstance(threads, bool) or not isinstance(threads, int) or not (
                1 <= threads <= numba.config.NUMBA_NUM_THREADS):
            raise ValueError(f"threads={threads!r} is out of range: allowed 1.."
                             f"{numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(threads)
    if out is not None:
        out = check_writable(out)
        if checkpoint is None:
            checkpoint = out.with_name(out.name + ".ckpt")
    if checkpoint is not None:
        checkpoint = check_writable(checkpoint)

    run = _Run(params, skin)
    meta = run.meta(t_end, snapshot_every)
    times = snapshot_times(t_end, snapshot_every)
    if checkpoint is not None and checkpoint.exists():
        run.load(checkpoint, meta)
    else:
        run.found()
        run.snapshot(0.0)
    k = len(run.times)  # next frame to produce
    t = run.times[-1]
    wall0 = time.perf_counter()
    wall_base = run.counters["wall_time_s"]
    last_ckpt = wall0
    n_ckpt = 0
    steps0 = run.integrator.stats()["steps"]
    bar = tqdm(total=float(t_end), initial=float(t), unit="t", file=sys.stderr,
               disable=not progress, dynamic_ncols=True, leave=False,
               bar_format="{l_bar}{bar}| t={n:.2f}/{total:.2f} [{elapsed}<{remaining}{postfix}]")
    try:
        while k < len(times):
            t_b = float(times[k])
            t = run.advance(t, t_b, bar=bar if progress else None, wall0=wall0, steps0=steps0)
            run.snapshot(t_b)
            k += 1
            now = time.perf_counter()
            if (checkpoint is not None and k < len(times)
                    and now - last_ckpt >= 60.0 * checkpoint_minutes):
                run.counters["wall_time_s"] = wall_base + (now - wall0)
                run.save(checkpoint, meta)
                last_ckpt = now
                n_ckpt += 1
                if stop_after_checkpoints is not None and n_ckpt >= stop_after_checkpoints:
                    raise SimulationInterrupted(f"stopped after {n_ckpt} checkpoint(s) at t={t}")
    finally:
        bar.close()
    run.counters["wall_time_s"] = wall_base + (time.perf_counter() - wall0)
    attrs = run.attrs(t_end, snapshot_every, threads or _threads())
    from ..trajectory import write_trajectory

    if out is not None:
        write_trajectory(out, run.times, run.frames, attrs)
        if checkpoint is not None and checkpoint.exists():
            checkpoint.unlink()
        path = out
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return ds.load()
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "traj.nc"
        write_trajectory(path, run.times, run.frames, attrs)
        with xr.open_dataset(path, engine="netcdf4") as ds:
            return ds.load()


def _threads() -> int:
    import numba

    return int(numba.get_num_threads())


def _number(key: str, value, ok, allowed: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{key}={value!r} must be a finite number ({allowed})")
    if not ok(float(value)):
        raise ValueError(f"{key}={value!r} is out of range: allowed {allowed}")
    return float(value)
