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
"""

from __future__ import annotations

import hashlib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
# The modules that define numba kernels (cache=True), and where the hash
# of their sources is kept.
SOURCES = ("chain_solve.py", "structure.py", "kernels/__init__.py", "kernels/body_kernels.py",
           "kernels/dispatch.py", "kernels/fmm.py", "kernels/panels.py", "kernels/series.py",
           "kernels/tree.py", "kernels/vortices.py")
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


drop_stale_cache()
