"""flexfin.kernels.jit_cache: numba's cache of the kernels dropped when any kernel
module's source changes (numba itself only checks each function's own
file)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from flexfin.kernels import jit_cache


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


_NESTED = textwrap.dedent("""
    import numpy as np
    from numba import njit, prange

    @njit(cache=True, parallel=True)
    def inner(x, out):
        for part in prange(2):
            for i in range(part, x.shape[0], 2):
                out[i] = 2.0 * x[i]

    @njit(cache=True)
    def outer(x):
        out = np.empty_like(x)
        inner(x, out)
        return out
    """)


def _run(tmp_path, code):
    script = "import sys; sys.path.insert(0, {!r})\n".format(str(tmp_path)) + code
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=300)


def test_a_cached_kernel_calling_a_parallel_one_runs_first_in_a_process(tmp_path):
    """numba issue #8578: the parallel kernel cached by one process, the
    serial kernel that calls it compiled (and cached) by a second; a third
    process whose first call is the serial kernel crashes unless numba's
    threads were started (as importing flexfin's kernels does)."""
    (tmp_path / "nested_kernels.py").write_text(_NESTED)
    x = "import numpy as np\nx = np.ones(9)\n"
    assert _run(tmp_path, x + "from nested_kernels import inner\n"
                          "inner(x, np.empty(9))\n").returncode == 0
    assert _run(tmp_path, x + "from nested_kernels import outer\nouter(x)\n").returncode == 0
    guarded = _run(tmp_path, x + "import flexfin.kernels\nfrom nested_kernels import outer\n"
                                 "print(outer(x).sum())\n")
    assert guarded.returncode == 0, guarded.stderr
    assert guarded.stdout.strip() == "18.0"
