"""The sweep's output folder: its files, the manifest, the folder lock,
temporary files, and the provenance (flexfin's version and git state) that
every file carries. The layout is described in docs/sweeps.md.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import socket
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from flexfin._version import __version__
from flexfin.results import read_summary
from flexfin.sweep.errors import SweepError, SweepFolderError
from flexfin.sweep.plan import SweepCase, SweepPlan

__all__ = ["MANIFEST", "SWEEP_COPY", "BASE_COPY", "LOCK", "MANIFEST_FORMAT", "TEMP_SUFFIXES",
           "git_state", "git_commit", "make_folder", "folder_lock", "remove_temp_files",
           "write_manifest", "read_manifest", "write_atomic", "read_error", "cases_to_run"]

MANIFEST = "cases.json"
SWEEP_COPY = "sweep.toml"
BASE_COPY = "base.toml"
LOCK = ".lock"
MANIFEST_FORMAT = "flexfin-sweep-1"
TEMP_SUFFIXES = (".tmp",)


# --------------------------------------------------------------------------
# Provenance
# --------------------------------------------------------------------------

@functools.lru_cache(maxsize=1)
def git_state() -> tuple[str, str]:
    """(commit, dirty) of the git checkout holding this package, or 'unknown'."""
    here = Path(__file__).resolve().parent.parent   # the flexfin package

    def git(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["git", "-C", str(here), *args], capture_output=True,
                              text=True, timeout=10, stdin=subprocess.DEVNULL)

    try:
        head = git("rev-parse", "HEAD")
        # Trust only a repository that tracks this very file, not one that
        # happens to enclose an installed copy (a venv inside a project).
        tracked = git("ls-files", "--error-unmatch", "__init__.py")
        if head.returncode or tracked.returncode:
            return "unknown", "unknown"
        status = git("status", "--porcelain", "--untracked-files=no")
        dirty = "unknown" if status.returncode else ("true" if status.stdout.strip() else "false")
        return head.stdout.strip(), dirty
    except (OSError, subprocess.SubprocessError):
        return "unknown", "unknown"


def git_commit() -> str:
    """``git rev-parse HEAD`` of flexfin's own checkout, or ``"unknown"``."""
    return git_state()[0]


# --------------------------------------------------------------------------
# Files of the output folder
# --------------------------------------------------------------------------

def make_folder(folder: Path) -> None:
    """Create the output folder (and its parents), or SweepFolderError."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise SweepFolderError(f"sweep error: cannot create {folder}: "
                               f"{err.strerror or err}") from None


def write_atomic(path: Path, text: str) -> None:
    """Write under a temporary name, then rename: never a half-written file."""
    tmp = path.with_name(path.name + f".{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def read_error(path: Path) -> dict[str, Any] | None:
    """A case's ``.error.json`` record, or None (none, or unreadable)."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


@contextlib.contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """Hold ``folder/.lock`` (flock) while a sweep writes there."""
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    path = folder / LOCK
    with open(path, "a+") as handle:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(f"sweep error: {folder}: another flexfin sweep is writing there "
                             f"(it holds {path}); wait for it or choose another folder") from None
        except OSError:
            pass  # a file system without locks (some NFS set-ups): go on
        try:
            handle.seek(0)
            handle.truncate()
            handle.write(f"{socket.gethostname()} {os.getpid()}\n")
            handle.flush()
        except OSError:
            pass
        yield


def remove_temp_files(folder: Path) -> int:
    """Remove what a killed run left half-written (we hold the folder lock)."""
    removed = 0
    for path in folder.iterdir():
        if path.name.endswith(TEMP_SUFFIXES) and path.name.startswith(
                ("case-", MANIFEST, SWEEP_COPY, BASE_COPY)):
            with contextlib.suppress(OSError):
                path.unlink()
                removed += 1
    return removed


def write_manifest(folder: Path, plan: SweepPlan) -> None:
    """Write ``sweep.toml``, ``base.toml`` and the manifest ``cases.json``."""
    header = f"# copy of {plan.source}, as run by flexfin {__version__}\n"
    write_atomic(folder / SWEEP_COPY, header + plan.text)
    write_atomic(folder / BASE_COPY, plan.base_toml)
    manifest = {
        "format": MANIFEST_FORMAT,
        "flexfin_version": __version__,
        "name": plan.name,
        "description": plan.spec.description,
        "source": plan.source,
        "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "shape": list(plan.shape),
        "axes": [a.to_json() for a in plan.axes],
        "base_case_toml": plan.base_toml,
        "cases": [{"index": list(c.index), "id": c.id, "file": c.file,
                   "values": c.values, "updates": c.updates} for c in plan.cases],
    }
    write_atomic(folder / MANIFEST, json.dumps(manifest, indent=1))


def read_manifest(folder: Path) -> dict[str, Any]:
    """The manifest of a sweep folder, or a SweepError saying why not."""
    try:
        manifest = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SweepError(f"sweep error: {folder}: not a sweep folder (no {MANIFEST})") from None
    except (OSError, ValueError) as err:
        raise SweepError(f"sweep error: {folder / MANIFEST}: cannot read: {err}") from None
    if manifest.get("format") != MANIFEST_FORMAT:
        raise SweepError(f"sweep error: {folder / MANIFEST}: unknown format "
                         f"{manifest.get('format')!r}")
    return manifest


def cases_to_run(plan: SweepPlan, folder: Path,
                 retry_failed: bool) -> tuple[list[SweepCase], int, int]:
    """(cases to run, one per id; how many are done; failures kept as they are)."""
    todo: list[SweepCase] = []
    seen: set[str] = set()
    done = kept = 0
    for case in plan.cases:
        if case.id in seen:
            continue
        seen.add(case.id)
        if read_summary(folder / case.file) is not None:
            done += 1
            continue
        record = read_error(folder / case.error_file)
        if record is not None and not retry_failed and record.get("kind") in ("simulation",
                                                                              "error"):
            kept += 1
            continue
        todo.append(case)
    return todo, done, kept
