"""Trajectory files: the simulator's output and the analysis' input (netCDF, CF ragged array).

Format (one file per simulated cell)
------------------------------------
Dimensions ``frame`` (snapshots) and ``agent`` (all agent observations of all frames, frame
after frame: a CF *contiguous ragged array*).

================  ===========  ========  ==============================================
variable          dims         dtype     meaning
================  ===========  ========  ==============================================
``time``          (frame,)     float64   simulated time, units of 1/(mean growth rate)
``count``         (frame,)     int32     agents in each frame; ``sample_dimension="agent"``
``x``, ``y``      (agent,)     float64   centre, units of sqrt(newborn area)
``theta``         (agent,)     float64   axis angle (rad); nematic: theta ~ theta + pi
``length``        (agent,)     float64   tip-to-tip length L
``id``            (agent,)     int64     unique agent id
``parent_id``     (agent,)     int64     parent's id (-1 for the founder)
``birth_time``    (agent,)     float32   time of the division that created the agent
``growth_rate``   (agent,)     float32   g_i
``overlap``       (agent,)     float32   max overlap delta over the agent's contacts (0 if none)
================  ===========  ========  ==============================================

Positions, angles and lengths stay float64: the analysis recomputes contacts (delta > 0) from
them, and float32 rounding (~5e-6 at r = 75) would flip contacts of vanishing overlap. The
rest is float32 (it only labels or reports). Global attributes carry every model parameter
(``P``, ``a_d``, ``domain``, ``width``, ``E``, ...), ``seed``, ``code_version``, the integrator
and its step statistics.

Contract
--------
- :func:`write_trajectory` writes atomically (see :mod:`microdomains.provenance`).
- :func:`open_trajectory` validates the file and raises ``ValueError`` naming the file and
  what is missing or inconsistent; it never returns a half-valid object.
- :meth:`Trajectory.frame` returns plain numpy arrays for one snapshot (possibly empty).
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMAT_NAME = "microdomains-trajectory"
FORMAT_VERSION = 1

#: per-observation variables and their on-disk dtypes
AGENT_VARS: dict[str, str] = {
    "x": "float64",
    "y": "float64",
    "theta": "float64",
    "length": "float64",
    "id": "int64",
    "parent_id": "int64",
    "birth_time": "float32",
    "growth_rate": "float32",
    "overlap": "float32",
}
#: global attributes every trajectory must carry
REQUIRED_ATTRS = ("P", "a_d", "domain", "width", "seed", "code_version")

_UNITS = {
    "time": "growth_time",
    "x": "sqrt_newborn_area",
    "y": "sqrt_newborn_area",
    "theta": "rad",
    "length": "sqrt_newborn_area",
    "birth_time": "growth_time",
    "growth_rate": "1/growth_time",
    "overlap": "sqrt_newborn_area",
}


def write_trajectory(
    path: str | os.PathLike,
    times: Sequence[float],
    frames: Sequence[Mapping[str, np.ndarray]],
    attrs: Mapping[str, object],
) -> Path:
    """Write snapshots as one trajectory file (atomically).

    Parameters
    ----------
    path : output file
    times : (n_frames,) snapshot times
    frames : one mapping per snapshot with every key of :data:`AGENT_VARS`, arrays of shape (n_i,)
    attrs : global attributes (must include :data:`REQUIRED_ATTRS` except ``code_version``,
        which is filled in); values must be numbers or strings (bools become 0/1).
    """
    import xarray as xr

    from .provenance import code_version, write_netcdf

    if len(times) != len(frames):
        raise ValueError(f"{len(times)} times but {len(frames)} frames")
    counts = np.array([len(f["x"]) for f in frames], dtype=np.int32)
    data = {}
    for name, dtype in AGENT_VARS.items():
        parts = [np.asarray(f[name], dtype=dtype) for f in frames]
        arr = np.concatenate(parts) if parts else np.zeros(0, dtype=dtype)
        data[name] = ("agent", arr, {"units": _UNITS[name]} if name in _UNITS else {})
    ds = xr.Dataset(
        data_vars={
            "count": ("frame", counts, {"sample_dimension": "agent",
                                        "long_name": "agents per frame"}),
            **data,
        },
        coords={"time": ("frame", np.asarray(times, dtype=np.float64),
                         {"units": _UNITS["time"]})},
    )
    clean = {}
    for k, v in attrs.items():
        if isinstance(v, bool | np.bool_):
            v = int(v)
        elif v is None:
            v = "none"
        clean[k] = v
    clean.setdefault("code_version", code_version())
    clean["format"] = FORMAT_NAME
    clean["format_version"] = FORMAT_VERSION
    clean["featureType"] = "trajectory_snapshots"
    missing = [k for k in REQUIRED_ATTRS if k not in clean]
    if missing:
        raise ValueError(f"trajectory attributes missing: {missing}")
    ds.attrs = clean
    return write_netcdf(ds, path)


@dataclass(frozen=True)
class Trajectory:
    """A validated trajectory held in memory: ``time`` (n_frames,), ``offsets`` (n_frames+1,),
    per-observation ``arrays`` and global ``attrs``."""

    path: str
    time: np.ndarray
    offsets: np.ndarray
    arrays: dict
    attrs: dict

    @property
    def n_frames(self) -> int:
        return len(self.time)

    def frame(self, i: int) -> dict[str, np.ndarray]:
        """Arrays of snapshot ``i`` (negative indices count from the end)."""
        if not -self.n_frames <= i < self.n_frames:
            raise IndexError(f"frame {i} out of range for {self.n_frames} frames in {self.path}")
        i %= self.n_frames
        lo, hi = self.offsets[i], self.offsets[i + 1]
        return {k: v[lo:hi] for k, v in self.arrays.items()}

    def frames(self) -> Iterator[tuple[float, dict[str, np.ndarray]]]:
        for i in range(self.n_frames):
            yield float(self.time[i]), self.frame(i)

    def frame_index(self, t: float) -> int:
        """Index of the snapshot nearest to time ``t``."""
        return int(np.argmin(np.abs(self.time - t)))


def open_trajectory(path: str | os.PathLike) -> Trajectory:
    """Read and validate a trajectory file; see the module docstring for the format.

    Raises
    ------
    FileNotFoundError
        The file does not exist (with the command that makes it).
    ValueError
        The file is not a readable netCDF trajectory, or variables/attributes are missing, or
        the ragged ``count`` does not add up to the ``agent`` dimension.
    """
    from .provenance import load_netcdf

    path = str(path)
    ds = load_netcdf(
        path, fmt=FORMAT_NAME, what="microdomains trajectory", rerun="simulation",
        make=f"'python -m microdomains simulate ... --out {path}' or the workflow target '{path}'",
    )
    missing = [v for v in ("time", "count", *AGENT_VARS) if v not in ds.variables]
    if missing:
        raise ValueError(f"trajectory {path!r} lacks variables {missing}")
    missing = [a for a in REQUIRED_ATTRS if a not in ds.attrs]
    if missing:
        raise ValueError(f"trajectory {path!r} lacks attributes {missing}")
    counts = ds["count"].values.astype(np.int64)
    n_obs = ds.sizes.get("agent", 0)
    if counts.sum() != n_obs:
        raise ValueError(
            f"trajectory {path!r} is inconsistent: counts add up to {counts.sum()} "
            f"but the agent dimension has {n_obs} entries"
        )
    offsets = np.concatenate([[0], np.cumsum(counts)])
    arrays = {k: ds[k].values for k in AGENT_VARS}
    attrs = dict(ds.attrs)
    return Trajectory(path, ds["time"].values.astype(np.float64), offsets, arrays, attrs)
