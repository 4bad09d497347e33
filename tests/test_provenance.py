"""Provenance and atomic output (microdomains.provenance, microdomains.trajectory)."""

import numpy as np
import pytest

from microdomains.provenance import atomic_path, check_writable, code_version
from microdomains.trajectory import AGENT_VARS, open_trajectory, write_trajectory


def _frame(n):
    return {k: np.arange(n).astype(v) for k, v in AGENT_VARS.items()}


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.nc"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("job died")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_check_writable_names_directory(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if __import__("os").geteuid() == 0:
            pytest.skip("running as root: permission bits do not stop writes")
        with pytest.raises(PermissionError, match="not writable"):
            check_writable(ro / "x.nc")
    finally:
        ro.chmod(0o700)


def test_check_writable_rejects_file_as_directory(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(PermissionError, match="not writable"):
        check_writable(blocker / "x.nc")


def test_code_version_has_package_version():
    assert code_version().startswith("0.1.0")


def test_trajectory_roundtrip_and_ragged_frames(tmp_path):
    p = tmp_path / "t.nc"
    write_trajectory(p, [0.0, 0.5, 1.0], [_frame(2), _frame(0), _frame(5)],
                     dict(P=1.0, a_d=4.0, domain=30.0, width=0.7, seed=3))
    t = open_trajectory(p)
    assert t.n_frames == 3
    assert [len(f["x"]) for _, f in t.frames()] == [2, 0, 5]
    np.testing.assert_array_equal(t.frame(-1)["id"], np.arange(5))
    assert t.attrs["seed"] == 3 and "code_version" in t.attrs


def test_open_trajectory_rejects_truncated_and_foreign(tmp_path):
    p = tmp_path / "t.nc"
    write_trajectory(p, [0.0], [_frame(100)], dict(P=1.0, a_d=4.0, domain=30.0, width=0.7, seed=1))
    data = p.read_bytes()
    (tmp_path / "trunc.nc").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="trunc.nc.*truncated"):
        open_trajectory(tmp_path / "trunc.nc")
    import xarray as xr

    xr.Dataset({"a": ("x", [1, 2])}).to_netcdf(tmp_path / "foreign.nc")
    with pytest.raises(ValueError, match="not a microdomains trajectory"):
        open_trajectory(tmp_path / "foreign.nc")
    with pytest.raises(FileNotFoundError, match="simulate"):
        open_trajectory(tmp_path / "missing.nc")


def test_atomic_output_has_normal_permissions(tmp_path):
    import os

    target = tmp_path / "out.txt"
    with atomic_path(target) as tmp:
        tmp.write_text("x")
    mask = os.umask(0)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask
