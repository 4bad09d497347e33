"""microdomains._jit: the numba cache directory follows the package's sources; the
OpenMP wait policy of multi-threaded runs."""

import os
import subprocess
import sys

import numba
import pytest
import xarray as xr

from microdomains import _jit


def test_cache_dir_is_keyed_by_the_source_hash():
    assert _jit.SOURCE_HASH in str(_jit.CACHE_DIR)
    assert numba.config.CACHE_DIR == str(_jit.CACHE_DIR)


def test_source_hash_changes_with_any_source_file(tmp_path, monkeypatch):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "b.py").write_text("y = 2\n")
    monkeypatch.setattr(_jit, "_PACKAGE", pkg)
    before = _jit._source_hash()
    (pkg / "b.py").write_text("y = 3\n")
    assert _jit._source_hash() != before


def test_configure_threads_sets_the_active_wait_policy_for_two_threads_only(monkeypatch):
    monkeypatch.delenv("OMP_WAIT_POLICY", raising=False)
    monkeypatch.setattr(_jit, "_threads_started", lambda: False)
    assert _jit.configure_threads(1) == "default"
    assert "OMP_WAIT_POLICY" not in os.environ  # one thread: no spinning worker
    assert _jit.configure_threads(2) == _jit.MULTI_THREAD_WAIT_POLICY == "ACTIVE"
    assert os.environ["OMP_WAIT_POLICY"] == "ACTIVE"
    monkeypatch.setenv("OMP_WAIT_POLICY", "PASSIVE")  # the user's choice is kept
    assert _jit.configure_threads(2) == "PASSIVE" and os.environ["OMP_WAIT_POLICY"] == "PASSIVE"
    monkeypatch.delenv("OMP_WAIT_POLICY")
    monkeypatch.setattr(_jit, "_threads_started", lambda: True)  # too late: nothing set
    assert _jit.configure_threads(2) == "unchanged" and "OMP_WAIT_POLICY" not in os.environ


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs two numba threads")
@pytest.mark.parametrize("threads,policy", [(1, "default"), (2, "ACTIVE")])
def test_simulate_cli_records_the_wait_policy_it_ran_with(tmp_path, threads, policy):
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    out = tmp_path / "traj.nc"
    subprocess.run([sys.executable, "-m", "microdomains", "simulate", "--domain", "6",
                    "--t-end", "0.5", "--seed", "1", "--threads", str(threads), "--out",
                    str(out), "--quiet"], check=True, env=env, capture_output=True)
    with xr.open_dataset(out) as ds:
        assert ds.attrs["omp_wait_policy"] == policy and ds.attrs["threads"] == threads


def _package_dispatchers():
    """Every numba dispatcher defined in a microdomains module (name, dispatcher)."""
    import importlib
    import pkgutil

    import microdomains

    found = {}
    for info in pkgutil.walk_packages(microdomains.__path__, "microdomains."):
        if info.name.startswith(("microdomains.figures", "microdomains.cli",
                                 "microdomains.__main__")):
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if isinstance(obj, numba.core.registry.CPUDispatcher) and (
                    obj.py_func.__module__ == info.name):
                found[f"{info.name}.{name}"] = obj
    return found


def test_every_compiled_kernel_is_saved_to_the_disk_cache():
    # a kernel numba cannot cache (e.g. numba.get_num_threads() inside a jitted function:
    # "uses dynamic globals") compiles again in every process: every workflow job and test
    # process pays its cold compile. After a short simulation, each kernel compiled (or
    # loaded) in this process must have an index file in the cache (numba's private
    # cache-file path: the public API does not expose it).
    if numba.config.DISABLE_JIT:
        pytest.skip("NUMBA_DISABLE_JIT: no kernels are compiled")
    from microdomains.sim import Params, simulate

    ds = simulate(Params(P=1.0, a_d=4.0, domain=14.0, seed=2), t_end=4.5, snapshot_every=1.5)
    assert int(ds["count"].values[-1]) > 10
    compiled = {k: d for k, d in _package_dispatchers().items() if d.overloads}
    assert len(compiled) > 10  # the simulator's kernels ran
    missing = sorted(k for k, d in compiled.items()
                     if not os.path.exists(d._cache._cache_file._index_path))
    assert not missing, f"kernels numba did not cache: {missing}"
