"""flexfin.jit_cache: numba's cache of the kernels dropped when any kernel
module's source changes (numba itself only checks each function's own
file)."""

from __future__ import annotations

from flexfin import jit_cache


def _package(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "kernels" / "__pycache__").mkdir(parents=True)
    (pkg / "kernels" / "tree.py").write_text("def helper(): return 1\n")
    (pkg / "kernels" / "fmm.py").write_text("from .tree import helper\n")
    caches = [pkg / "kernels" / "__pycache__" / name for name in ("fmm.f-1.py311.nbi",
                                                                 "fmm.f-1.py311.1.nbc")]
    for path in caches:
        path.write_bytes(b"compiled")
    return pkg, ("kernels/tree.py", "kernels/fmm.py"), pkg / "__pycache__" / "stamp", caches


def test_a_changed_helper_drops_the_cache_of_the_modules_that_use_it(tmp_path):
    pkg, sources, stamp, caches = _package(tmp_path)
    assert jit_cache.drop_stale_cache(pkg, sources, stamp)  # no stamp yet: dropped, stamped
    assert not any(path.exists() for path in caches)
    assert stamp.read_text().strip() == jit_cache.sources_hash(pkg, sources)
    for path in caches:  # numba compiles and caches again
        path.write_bytes(b"compiled")
    assert not jit_cache.drop_stale_cache(pkg, sources, stamp)  # nothing changed: kept
    assert all(path.exists() for path in caches)
    (pkg / "kernels" / "tree.py").write_text("def helper(x): return x\n")  # only the helper's file
    assert jit_cache.drop_stale_cache(pkg, sources, stamp)
    assert not any(path.exists() for path in caches)
    other = pkg / "notes.txt"  # files other than numba's are never touched
    other.write_text("keep")
    jit_cache.drop_stale_cache(pkg, sources, stamp)
    assert other.read_text() == "keep"


def test_the_package_stamp_matches_its_kernels_after_import():
    import flexfin.kernels  # noqa: F401

    assert jit_cache.STAMP.read_text().strip() == jit_cache.sources_hash()
    assert all((jit_cache.PACKAGE / name).exists() for name in jit_cache.SOURCES)
