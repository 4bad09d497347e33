"""The one place where numba JIT options live.

Every kernel in the package is decorated with :func:`njit` (serial) or :func:`njit_parallel`
(``prange`` loops). ``cache=True`` keeps compiled code across processes (the workflow starts
one process per job); ``fastmath`` stays off so results do not depend on reassociation and
the same seed gives the same bits.

Cache validity: numba keys a cached kernel by its *own* source file only, so a kernel that
calls a kernel of another module (forces -> contact -> shapes) would silently keep stale
machine code after that other module changed. To rule this out for the whole package, the
cache lives in a directory named after a hash of every source file of the package
(:data:`SOURCE_HASH`): any edit anywhere gives a fresh cache (one cold compile), and the old
directories are pruned. The base directory is ``$NUMBA_CACHE_DIR`` when set, else
``~/.cache/microdomains/numba``.

Set ``NUMBA_DISABLE_JIT=1`` to run the kernels as plain Python (slow; for coverage).

Threads: :func:`configure_threads` (called by ``microdomains simulate`` before numba's
threading layer starts) lets a run on two or more threads keep its OpenMP worker spinning
between parallel regions (``OMP_WAIT_POLICY=ACTIVE``) unless the variable is set (see
:data:`MULTI_THREAD_WAIT_POLICY`). Results do not depend on it (bit-identical).
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
from pathlib import Path

import numba

_PACKAGE = Path(__file__).resolve().parent
#: how many per-source-hash cache directories to keep (others are pruned, oldest first)
KEEP_CACHES = 4


def _source_hash() -> str:
    digest = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        digest.update(str(path.relative_to(_PACKAGE)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _set_cache_dir() -> Path:
    base = Path(os.environ.get("NUMBA_CACHE_DIR") or Path.home() / ".cache/microdomains/numba")
    cache = base / f"microdomains-{SOURCE_HASH}"
    try:
        cache.mkdir(parents=True, exist_ok=True)
        os.utime(cache)
        old = sorted(base.glob("microdomains-*"), key=lambda p: p.stat().st_mtime)
        for stale in old[:-KEEP_CACHES]:
            shutil.rmtree(stale, ignore_errors=True)
    except OSError:
        return Path(numba.config.CACHE_DIR or "")
    numba.config.CACHE_DIR = str(cache)
    return cache


SOURCE_HASH = _source_hash()
CACHE_DIR = _set_cache_dir()

JIT_OPTIONS: dict = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}

#: OpenMP wait policy of a run on >= 2 threads (unless OMP_WAIT_POLICY is set). Measured on
#: this kind of machine (benchmarks/results/wait_policy.md, five runs of three rounds, one
#: process per setting): never slower than the default, faster in nine of ten comparisons
#: (two-thread D = 150 steps after the BLAS fix of spectral_estimate: 1.78x one thread
#: against 1.73x, packed scene 1.62x against 1.53x): the worker does not sleep between the
#: two parallel regions of every force evaluation. Not for one thread: an idle worker
#: spinning would take the core of a second one-thread cell (the paper config runs two at
#: once; a one-thread run never starts the worker)
MULTI_THREAD_WAIT_POLICY = "ACTIVE"


def _threads_started() -> bool:
    from numba.np.ufunc import parallel

    return bool(getattr(parallel, "_is_initialized", True))


def configure_threads(threads: int) -> str:
    """Prepare the OpenMP environment of a process that will run ``threads`` numba threads.

    Must run before numba's threading layer starts (the first parallel kernel or
    ``numba.get/set_num_threads``), which reads the environment once. Returns the wait policy
    in effect: the user's ``OMP_WAIT_POLICY`` if set; :data:`MULTI_THREAD_WAIT_POLICY` (now
    set) for ``threads >= 2``; ``"default"`` for one thread; ``"unchanged"`` when the
    threading layer had already started (nothing is set then).
    """
    user = os.environ.get("OMP_WAIT_POLICY")
    if user:
        return user
    if _threads_started():
        return "unchanged"
    if int(threads) >= 2:
        os.environ["OMP_WAIT_POLICY"] = MULTI_THREAD_WAIT_POLICY
        return MULTI_THREAD_WAIT_POLICY
    return "default"


njit = functools.partial(numba.njit, **JIT_OPTIONS)
njit_parallel = functools.partial(numba.njit, parallel=True, **JIT_OPTIONS)
prange = numba.prange
