"""Provenance and safe output: the code version recorded in every file, atomic writes.

Contract
--------
- :func:`code_version` returns ``"<package version>+g<commit>[.dirty]"`` when the package runs
  from a git checkout, else the package version. It never raises.
- :func:`atomic_path` yields a temporary path beside the target; the target appears (by
  ``os.replace``) only when the block finishes without an exception, so a failed job never
  leaves a file that looks complete.
- :func:`check_writable` fails before any work when the output directory cannot be written.
- :func:`load_netcdf` reads a whole netCDF file of a given ``format`` attribute, or fails with
  an error naming the file, what is wrong and the command that makes it.
"""

from __future__ import annotations

import contextlib
import functools
import os
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

from . import __version__


@functools.cache
def code_version() -> str:
    """Package version plus the git commit of the source tree (``.dirty`` if modified)."""
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short=12", "HEAD"], cwd=here, capture_output=True,
            text=True, timeout=10, check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", "."], cwd=here,
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return __version__
    if not commit:
        return __version__
    return f"{__version__}+g{commit}" + (".dirty" if dirty else "")


def check_writable(path: str | os.PathLike) -> Path:
    """Create the parent directory of ``path`` and check that a file can be written there.

    Raises
    ------
    PermissionError
        Naming the directory, before any expensive work starts.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=parent, prefix=".write-test-"):
            pass
    except OSError as exc:
        raise PermissionError(
            f"cannot write output {str(path)!r}: directory {str(parent)!r} is not writable "
            f"({exc.strerror or exc}); choose another --out path or fix the permissions"
        ) from exc
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary file path beside ``path``; move it onto ``path`` on success only.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_path(d / "out.txt") as tmp:
    ...     _ = tmp.write_text("done")
    >>> (d / "out.txt").read_text()
    'done'
    """
    path = check_writable(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o666 & ~_umask())  # mkstemp creates 0600; outputs are shared
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


def write_netcdf(ds, path: str | os.PathLike, *, encoding: dict | None = None) -> Path:
    """Write an xarray Dataset to netCDF4 atomically (zlib level 4 on every numeric variable
    unless ``encoding`` says otherwise) and stamp ``code_version`` if absent."""
    path = Path(path)
    enc = {}
    for name, var in ds.data_vars.items():
        if var.dtype.kind in "fiub":
            enc[name] = {"zlib": True, "complevel": 4}
    enc.update(encoding or {})
    ds = ds.copy()
    ds.attrs.setdefault("code_version", code_version())
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4", encoding=enc)
    return path


def load_netcdf(path: str | os.PathLike, *, fmt: str, what: str, make: str, rerun: str):
    """Load a netCDF file written by this package and check its ``format`` attribute.

    Parameters
    ----------
    path : the file
    fmt : expected value of the global attribute ``format``
    what : what the file is, for messages (``"microdomains trajectory"``)
    make : how to make it, quoted as it should appear in the missing-file message
    rerun : the step to rerun when it is unreadable (``"simulation"``, ``"analysis"``)

    Raises
    ------
    FileNotFoundError
        The file does not exist (with ``make``).
    ValueError
        Unreadable or truncated, or of another format.
    """
    import xarray as xr

    path = str(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"{what} {path!r} does not exist; make it with {make}")
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            ds.load()
    except Exception as exc:  # netCDF4 raises OSError/RuntimeError on truncated files
        raise ValueError(
            f"{path!r} is not a readable netCDF file ({type(exc).__name__}: {exc}); "
            f"it may be truncated: delete it and rerun its {rerun}"
        ) from exc
    if ds.attrs.get("format") != fmt:
        raise ValueError(
            f"{path!r} is not a {what} (attribute format="
            f"{ds.attrs.get('format')!r}, expected {fmt!r})"
        )
    return ds
