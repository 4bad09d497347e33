"""The simulated system as seen by an integrator: state + neighbour list + right-hand side.

Contract
--------
- :meth:`System.prepare` (called by the driver between steps) makes the neighbour list valid
  for the current state; when it rebuilds, it also drops tombstones and sorts the agents by
  cell (cache locality), so slot indices change only here and in :meth:`System.refresh`.
- :meth:`System.rhs` returns ``(vx, vy, omega, overlap)`` (n,) for the current state (valid
  after :meth:`prepare`) or for trial coordinates ``x, y, theta`` of the same agents (then the
  list is checked and, if needed, rebuilt in place without reordering). Lengths are those of
  the state: growth is an event between steps.
- An integrator only moves ``state.x, state.y, state.theta``; it never resizes the state.
"""

from __future__ import annotations

import contextlib

import numba
import numpy as np

from .forces import velocities
from .neighbours import NeighbourList
from .params import Params
from .state import State

#: below this many agent slots the parallel kernels run on one thread: a parallel region
#: costs ~5-10 us to launch on an idle machine and milliseconds when the cores are
#: oversubscribed, more than the work of a small system. Results do not depend on it.
PARALLEL_MIN_AGENTS = 500


@contextlib.contextmanager
def _serial_if_small(n: int):
    """Run the body on one thread when ``n < PARALLEL_MIN_AGENTS`` (callers on the hot path
    test ``n`` first and skip the context manager)."""
    if n >= PARALLEL_MIN_AGENTS:
        yield
        return
    before = numba.get_num_threads()
    if before == 1:
        yield
        return
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


class System:
    """State, neighbour list and force evaluation of one simulation."""

    def __init__(self, params: Params, state: State, skin: float) -> None:
        self.params = params
        self.state = state
        self.width = params.width
        self.nlist = NeighbourList(self.width, skin)
        self._work: dict = {}
        self.n_rhs = 0

    def refresh(self) -> None:
        """Rebuild the list, drop tombstones, sort agents by cell."""
        s = self.state
        with _serial_if_small(s.n):
            order = self.nlist.build(s.x, s.y, s.length, s.alive)
        s.permute(order)
        self.nlist.relabel(order)

    def prepare(self) -> None:
        """Make the list valid for the current state (rebuild + sort if the criterion fails)."""
        s = self.state
        if not self.nlist.is_valid(s.x, s.y, s.length, s.alive):
            self.refresh()

    def rhs(self, x: np.ndarray | None = None, y: np.ndarray | None = None,
            theta: np.ndarray | None = None):
        """Velocities ``(vx, vy, omega)`` and overlaps, (n,) each, views into scratch arrays
        (copy them if you need them after the next call)."""
        s = self.state
        if x is None:
            x, y, theta = s.x, s.y, s.theta
        elif not self.nlist.is_valid(x, y, s.length, s.alive):
            with _serial_if_small(s.n):
                self.nlist.build(x, y, s.length, s.alive)
            # built on trial coordinates: keep the slot order (no relabel), twins dropped
        self.n_rhs += 1
        if s.n >= PARALLEL_MIN_AGENTS:
            return self._velocities(x, y, theta)
        with _serial_if_small(s.n):
            return self._velocities(x, y, theta)

    def _velocities(self, x: np.ndarray, y: np.ndarray, theta: np.ndarray):
        s = self.state
        p = self.params
        return velocities(p.P, self.width, p.E, p.kappa, x, y, theta, s.length, s.alive,
                          self.nlist, self._work, p.contact == "single_point")
