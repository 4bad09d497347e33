"""Time integrators of the overdamped equations of motion, swappable by name.

Contract (an integrator is a small state plus a step function, as in jax-md ``simulate``)
----------------------------------------------------------------------------------------
- A subclass of :class:`Integrator` registers itself in :data:`INTEGRATORS` under its
  ``name``; :func:`make_integrator` builds it from :class:`~microdomains.sim.Params`
  (``params.integrator`` and the fields it uses: ``dt``, ``max_displacement``, ...).
- ``step(system, t, t_stop) -> t_new`` advances ``system.state`` positions and angles from
  ``t`` to ``t_new <= t_stop`` (exactly ``t_stop`` when it gets there), calling
  ``system.rhs`` as often as it needs. The driver has called ``system.prepare()`` before, and
  applies growth, division and removal after (events between steps), so ``step`` never sees a
  change of the agent set.
- ``stats()`` returns counters for the output attributes (at least ``steps``, ``rhs_evals``,
  ``max_step_displacement``, ``max_step_rotation``); ``get_state()`` / ``set_state()``
  round-trip the integrator's own state (plain floats) through a checkpoint, so a resumed run
  continues bit-identically.

To add an integrator: subclass, set ``name``, implement ``step`` (update ``self._stats``),
and add the name to :data:`microdomains.sim.params.INTEGRATOR_NAMES` and the config schema.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from .._jit import njit
from .params import Params

#: relative slack when counting the remaining steps of a segment (absorbs round-off in t)
STEP_COUNT_RTOL = 1e-9
#: a step that turns some agent by more than this (rad; the clustering tolerance) is counted
#: in ``large_rotation_steps``: a symptom of an unstable or inaccurate step
ROTATION_WARN = 0.05

INTEGRATORS: dict[str, type[Integrator]] = {}


@njit
def _euler_update(x, y, theta, vx, vy, om, h):
    """q += h * v in place; returns (max |dr|, max |dtheta|) of this step."""
    dmax = 0.0
    rmax = 0.0
    for i in range(len(x)):
        dx = h * vx[i]
        dy = h * vy[i]
        dt = h * om[i]
        x[i] += dx
        y[i] += dy
        theta[i] += dt
        d = dx * dx + dy * dy
        if d > dmax:
            dmax = d
        if abs(dt) > rmax:
            rmax = abs(dt)
    return np.sqrt(dmax), rmax


class Integrator:
    """Base class: bookkeeping of step statistics (see module docstring)."""

    name: ClassVar[str] = ""

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if cls.name:
            INTEGRATORS[cls.name] = cls

    def __init__(self, params: Params) -> None:
        self.params = params
        self._stats = {"steps": 0.0, "rhs_evals": 0.0, "rejected_steps": 0.0,
                       "max_step_displacement": 0.0, "max_step_rotation": 0.0,
                       "dt_min": math.inf, "dt_max": 0.0, "large_rotation_steps": 0.0}

    def step(self, system, t: float, t_stop: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def _record(self, h: float, disp: float, rot: float, evals: int) -> None:
        s = self._stats
        s["steps"] += 1
        s["rhs_evals"] += evals
        s["max_step_displacement"] = max(s["max_step_displacement"], disp)
        s["max_step_rotation"] = max(s["max_step_rotation"], rot)
        if rot > ROTATION_WARN:
            s["large_rotation_steps"] += 1
        s["dt_min"] = min(s["dt_min"], h)
        s["dt_max"] = max(s["dt_max"], h)

    def stats(self) -> dict[str, float]:
        return dict(self._stats)

    def get_state(self) -> dict[str, float]:
        return dict(self._stats)

    def set_state(self, state: dict[str, float]) -> None:
        self._stats.update({k: float(v) for k, v in state.items()})


class Euler(Integrator):
    """Explicit Euler, q_{n+1} = q_n + h f(q_n), with the fixed step ``params.dt``.

    Each segment [t, t_stop] (between snapshots) is cut into equal steps
    h = (t_stop - t) / ceil((t_stop - t) / dt) <= dt, so snapshots fall on step boundaries.
    Stable for h below about 2 / lambda_max of the contact stiffness (see issue 9).
    """

    name = "euler"

    def step(self, system, t: float, t_stop: float) -> float:
        remaining = t_stop - t
        if not remaining > 0.0:
            raise ValueError(f"step from t={t!r} to t_stop={t_stop!r}: nothing to do")
        n = max(1, math.ceil(remaining / self.params.dt * (1.0 - STEP_COUNT_RTOL)))
        h = remaining / n
        vx, vy, om, _ = system.rhs()
        s = system.state
        disp, rot = _euler_update(s.x, s.y, s.theta, vx, vy, om, h)
        self._record(h, disp, rot, 1)
        return t_stop if n == 1 else t + h


class Heun(Integrator):
    """Heun's method (explicit trapezoidal rule, second order) with the fixed step
    ``params.dt``, cut into equal steps per segment as :class:`Euler`:

        k1 = f(q_n),  k2 = f(q_n + h k1),  q_{n+1} = q_n + (h/2)(k1 + k2).

    Two right-hand sides per step; the second at trial coordinates (the neighbour list is
    checked, and rebuilt if needed, for them). No error control (see issue 9).
    """

    name = "heun"

    def step(self, system, t: float, t_stop: float) -> float:
        remaining = t_stop - t
        if not remaining > 0.0:
            raise ValueError(f"step from t={t!r} to t_stop={t_stop!r}: nothing to do")
        n = max(1, math.ceil(remaining / self.params.dt * (1.0 - STEP_COUNT_RTOL)))
        h = remaining / n
        s = system.state
        q0 = (s.x.copy(), s.y.copy(), s.theta.copy())
        k1 = [a.copy() for a in system.rhs()[:3]]
        trial = [q + h * k for q, k in zip(q0, k1, strict=True)]
        k2 = system.rhs(*trial)[:3]
        for arr, q, a, b in zip((s.x, s.y, s.theta), q0, k1, k2, strict=True):
            arr[:] = q + 0.5 * h * (a + b)
        disp = float(np.sqrt(np.max((s.x - q0[0]) ** 2 + (s.y - q0[1]) ** 2))) if s.n else 0.0
        rot = float(np.max(np.abs(s.theta - q0[2]))) if s.n else 0.0
        self._record(h, disp, rot, 2)
        return t_stop if n == 1 else t + h


def make_integrator(params: Params) -> Integrator:
    """The integrator named ``params.integrator``."""
    try:
        cls = INTEGRATORS[params.integrator]
    except KeyError:
        raise ValueError(
            f"integrator={params.integrator!r} is not implemented; available: "
            f"{sorted(INTEGRATORS)}"
        ) from None
    return cls(params)
