"""The agent-based simulator of ``shared/MODEL.md``: growth, division, contacts, overdamped
motion, output, restart.

Public API: :class:`Params` (validated parameters) and :func:`simulate` (one cell ->
trajectory ``xarray.Dataset``, optionally written to a file). Modules:

- :mod:`.params` parameters; :mod:`.state` structure of arrays;
- :mod:`.neighbours` Verlet list with skin and rebuild criterion (cell list);
- :mod:`.forces` contact forces + mobility (deterministic parallel reduction);
- :mod:`.system` what an integrator sees; :mod:`.integrators` swappable integrators;
- :mod:`.run` the driver (events, snapshots, checkpoints, output).
"""

from .params import INTEGRATOR_NAMES, Params
from .run import SimulationInterrupted, simulate

__all__ = ["Params", "simulate", "SimulationInterrupted", "INTEGRATOR_NAMES"]
