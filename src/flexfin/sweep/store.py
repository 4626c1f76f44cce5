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
from flexfin.results.netcdf import write_atomic
from flexfin.results.result import read_summary
from flexfin.sweep.errors import SweepError, SweepFolderError, write_error_text
from flexfin.sweep.plan import SweepCase, SweepPlan

__all__ = ["MANIFEST", "SWEEP_COPY", "BASE_COPY", "LOCK", "MANIFEST_FORMAT", "TEMP_SUFFIXES",
           "git_state", "git_commit", "make_folder", "folder_lock", "remove_temp_files",
           "check_folder", "write_manifest", "read_manifest", "write_atomic", "read_error",
           "cases_to_run"]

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


def read_error(path: Path) -> dict[str, Any] | None:
    """A case's ``.error.json`` record, or None (none, or unreadable)."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


@contextlib.contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """Hold ``folder/.lock`` (flock) while a sweep writes there.

    The lock file is opened without following a symbolic link and without
    truncating it (``O_NOFOLLOW``, no ``O_TRUNC``): a ``.lock`` that is a
    link, or not a plain file of its own, is refused and left as it is.
    """
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        yield
        return
    path = folder / LOCK
    fd = _open_lock(path, folder)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(f"sweep error: {folder}: another flexfin sweep is writing there "
                             f"(it holds {path}); wait for it or choose another folder") from None
        except OSError:
            pass  # a file system without locks (some NFS set-ups): go on
        with contextlib.suppress(OSError):
            os.ftruncate(fd, 0)  # our own plain file (checked): who holds it
            os.pwrite(fd, f"{socket.gethostname()} {os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)


def _open_lock(path: Path, folder: Path) -> int:
    """The descriptor of the lock file: created, or opened as it is, never
    through a link; refused if it is not a plain file with one name."""
    import stat

    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0) \
        | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, flags, 0o644)
    except OSError as err:
        if path.is_symlink():
            raise SweepError(f"sweep error: {folder}: {path} is a symbolic link; flexfin "
                             "does not follow it: remove it, or choose another folder") from None
        raise SweepFolderError(f"sweep error: cannot write {path}: "
                               f"{write_error_text(err)}") from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode) or info.st_nlink != 1:
        os.close(fd)
        what = "not a plain file" if not stat.S_ISREG(info.st_mode) else \
            "a hard link to another file"
        raise SweepError(f"sweep error: {folder}: {path} is {what}; remove it, or "
                         "choose another folder")
    return fd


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


def _own_file(name: str) -> bool:
    """Could a sweep have written this file (without a manifest yet)?"""
    return name == LOCK or (name.startswith("case-") and name.endswith(
        (".nc", ".error.json") + TEMP_SUFFIXES)) or (
        name.startswith((MANIFEST, SWEEP_COPY, BASE_COPY)) and name.endswith(TEMP_SUFFIXES))


def _same_sweep(manifest: dict[str, Any], plan: SweepPlan) -> bool:
    """The same sweep, perhaps edited (values added, a resolution changed):
    the same name and the same axes (names and keys)."""
    axes = [(a.get("name"), [k.get("key") for k in a.get("keys", [])])
            for a in manifest.get("axes", [])]
    return (manifest.get("name") == plan.name
            and manifest.get("solver", "nonlinear") == plan.spec.solver
            and axes == [(a.name, list(a.keys)) for a in plan.axes])


def check_folder(folder: Path, plan: SweepPlan, force: bool = False) -> None:
    """Refuse a folder the sweep must not write into (we hold its lock).

    A folder without a manifest must be new or hold only what a sweep
    writes (so ``-o .`` never overwrites the user's ``base.toml``); one with
    a manifest must hold this sweep (same name and axes) unless ``force``.
    """
    if (folder / MANIFEST).exists() or (folder / MANIFEST).is_symlink():
        manifest = read_manifest(folder)
        if not force and not _same_sweep(manifest, plan):
            axes = ", ".join(str(a.get("name")) for a in manifest.get("axes", []))
            raise SweepError(f"sweep error: {folder}: holds another sweep "
                             f"(\"{manifest.get('name')}\", axes {axes}); choose a new folder "
                             "with -o, or --force (force=True) to make it this sweep's (its "
                             "files stay, unlisted)")
        return
    foreign = sorted(entry.name for entry in folder.iterdir() if not _own_file(entry.name))
    if foreign:
        shown = ", ".join(foreign[:3]) + (f" and {len(foreign) - 3} more" if len(foreign) > 3
                                          else "")
        raise SweepError(f"sweep error: {folder}: holds files that are not a sweep's ({shown}); "
                         "a sweep writes into a new or empty folder or its own: choose "
                         "another with -o")


def write_manifest(folder: Path, plan: SweepPlan) -> None:
    """Write the manifest ``cases.json``, then ``sweep.toml`` and ``base.toml``
    (in that order: copies are only ever written into a sweep's folder)."""
    manifest = {
        "format": MANIFEST_FORMAT,
        "flexfin_version": __version__,
        "name": plan.name,
        "solver": plan.spec.solver,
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
    header = f"# copy of {plan.source}, as run by flexfin {__version__}\n"
    write_atomic(folder / SWEEP_COPY, header + plan.text)
    write_atomic(folder / BASE_COPY, plan.base_toml)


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
        if read_summary(folder / case.file, case.id) is not None:
            done += 1
            continue
        record = read_error(folder / case.error_file)
        if record is not None and not retry_failed and record.get("kind") in ("simulation",
                                                                              "error"):
            kept += 1
            continue
        todo.append(case)
    return todo, done, kept
