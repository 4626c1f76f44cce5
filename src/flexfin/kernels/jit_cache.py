"""Numba's on-disk cache of flexfin's compiled kernels, kept in step with
their sources.

Numba (``cache=True``) stores each compiled function next to its module
(``__pycache__/*.nbi``, ``*.nbc``) and reuses it while *that module's* file
is unchanged; it does not look at the modules whose functions were
compiled into it.  A kernel of ``kernels/fmm.py`` that calls a helper of
``kernels/tree.py`` therefore keeps the old helper after ``tree.py``
changes (a ``git pull`` in an editable install, an edit): measured, a
stale upward pass gave the old series without a sign, and a stale tree
walk whose helper had gained an argument crashed the interpreter.  So,
on the first import of any module with compiled kernels, a hash of all
of them is compared with the one written when the cache was last
dropped; where they differ, flexfin's own cache files are deleted (numba
then compiles afresh, once) and the new hash is written.  A package
directory that cannot be written is left alone (numba then caches
elsewhere, and an installed release changes all its files at once).

A second flaw of numba's cache is guarded against here too (numba issue
#8578, open; seen with numba 0.68): a cached kernel without threads of its
own that calls a parallel one does not start numba's thread pool when it
is loaded, if it was compiled in a process that loaded the parallel callee
from the cache; called before any parallel kernel of the process, it
crashes the interpreter (measured on a serial tree walk calling a
parallel one).  flexfin's parallel kernels are all called from Python;
tests/unit/test_jit_cache.py builds such a pair to check the guard.  The
pool is therefore started on the first import of the kernels
(:func:`start_numba_threads`, ~20 ms; a run starts it anyway).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent  # the flexfin package
# The modules that define numba kernels (cache=True), and where the hash
# of their sources is kept.
SOURCES = ("structure/chain_solve.py", "fluid/dense_solve.py", "fluid/boundary_layer.py",
           "structure/chain.py", "kernels/__init__.py", "kernels/body_kernels.py",
           "kernels/dispatch.py",
           "kernels/fmm.py", "kernels/fmm_expansions.py", "kernels/fmm_self.py",
           "kernels/near.py", "kernels/panels.py", "kernels/series.py", "kernels/tree.py",
           "kernels/vortices.py")
STAMP = PACKAGE / "__pycache__" / "numba-sources.sha256"


def sources_hash(package: Path = PACKAGE, sources=SOURCES) -> str:
    """SHA-256 of the kernel modules' sources, in a fixed order."""
    digest = hashlib.sha256()
    for name in sources:
        path = package / name
        digest.update(name.encode())
        digest.update(path.read_bytes() if path.exists() else b"")
    return digest.hexdigest()


def drop_stale_cache(package: Path = PACKAGE, sources=SOURCES, stamp: Path = STAMP) -> bool:
    """Delete the package's numba cache files if the kernels' sources
    changed since the hash in ``stamp`` was written, and write the new
    one; True when files were dropped (or the stamp first written)."""
    try:
        current = sources_hash(package, sources)
        if stamp.exists() and stamp.read_text().strip() == current:
            return False
        for pattern in ("*.nbi", "*.nbc"):
            for path in package.rglob(pattern):
                path.unlink(missing_ok=True)
        stamp.parent.mkdir(parents=True, exist_ok=True)
        stamp.write_text(current + "\n")
        return True
    except OSError:  # a read-only install: numba caches elsewhere
        return False


def start_numba_threads() -> None:
    """Start numba's thread pool (what loading a cached parallel kernel
    does), so that a cached kernel calling a parallel one finds it
    running (module docstring)."""
    try:
        from numba.np.ufunc.parallel import _launch_threads
    except ImportError:  # a numba without this private entry point
        return
    _launch_threads()


drop_stale_cache()
start_numba_threads()
