"""The numba cache directory follows the package's sources (microdomains._jit)."""

import numba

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
