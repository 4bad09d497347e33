"""The one place where numba JIT options live.

Every kernel in the package is decorated with :func:`njit` (serial) or :func:`njit_parallel`
(``prange`` loops). ``cache=True`` keeps compiled code across processes (the workflow starts
one process per job); ``fastmath`` stays off so results do not depend on reassociation and
the same seed gives the same bits.

Set ``NUMBA_DISABLE_JIT=1`` to run the kernels as plain Python (slow; for coverage).
"""

from __future__ import annotations

import functools

import numba

JIT_OPTIONS: dict = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}

njit = functools.partial(numba.njit, **JIT_OPTIONS)
njit_parallel = functools.partial(numba.njit, parallel=True, **JIT_OPTIONS)
prange = numba.prange
