"""Compiling a cold run's later kernels ahead, on the second core.

Numba compiles a kernel at its first call, in the calling process, one
after the other: a first run with an empty cache spends nearly all its
time compiling, on one core.  The kernels a run reaches after its first
solves are known in advance (:data:`AHEAD`: the body's tree walk of the
roll-up, the wake's potential on the body by the tree, and the FMM of the
wake's potential (and gradient) that a default-resolution run may reach in
its last cycles: :data:`KERNELS`), so :func:`start` compiles them into numba's on-disk cache in
a second process while the run compiles the others.  Before its first call
of one of them the run waits (:func:`wait_for`) until that kernel's cache
index is written, then loads it from the cache instead of compiling it a
second time.  While it waits, the run compiles the kernels it calls later
itself (:data:`FILL_INS`, each by a call on a few panels of the run's
argument types), so that the wait is not idle: a rigid run's first roll-up
waits for the body's tree walk, the largest kernel, while the wake's own
sums, its tree on the body and the cut's search compile meanwhile.  A
hinged run has more of its own to compile (its structure, the blocks of
its elements): the second process makes the wake's tree, the cut's
search and the wake's direct gradient after the walk, and the run's
structure (registered by the package above, :func:`register_fill_in`) is
among its fill-ins.

Nothing about the numbers changes: which kernel a sum takes still depends
only on its size (``dispatch``), and a kernel loaded from the cache is the
one the run would have compiled (the same numba, machine and argument
types).  Should the second process fail, or numba's private cache
attributes be missing, the run compiles what it needs itself, as without
this module.
"""

from __future__ import annotations

import atexit
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from flexfin.kernels import fmm, panels, tree, vortices
from flexfin.kernels.fmm_expansions import FMM_TOL


def _few_panels():
    """A few panels and targets of a run's argument types."""
    q1 = np.column_stack([np.linspace(0.0, 1.0, 8), np.zeros(8)])
    q2 = q1 + np.array([0.1, 0.0])
    targets = np.column_stack([np.linspace(0.0, 1.0, 5), np.full(5, 0.3)])
    return targets, q1, q2, np.ones(8)


def _body_tree():
    targets, q1, q2, strengths = _few_panels()
    tree._walk_tree_serial(targets, q1, q2, strengths, strengths, 1.0e-10)


def _doublet_tree():
    tree.doublet_potential_tree(*_few_panels())


def _doublet_gradient_fmm():
    targets, q1, q2, mu = _few_panels()
    fmm.doublet_potential_gradient_fmm_in_order_serial(targets, q1, q2, mu, FMM_TOL,
                                                       fmm.panel_order(q1, q2))


def _doublet_fmm_in_order():
    targets, q1, q2, mu = _few_panels()
    order = fmm.kd_order(0.5 * (q1 + q2))
    fmm.doublet_potential_fmm_in_order_serial(targets, q1, q2, mu, FMM_TOL, order)


def _wake_self():
    _, q1, _, strengths = _few_panels()
    vortices.vortex_self_velocity_serial(q1, strengths, 0.01)


def _wake_direct():
    targets, q1, _, strengths = _few_panels()
    vortices.vortex_velocity_direct(targets, q1, strengths, 0.01)


def _cut_search():
    targets, q1, q2, strengths = _few_panels()
    panels.panels_across_loop(q1, q2, strengths, targets)


def _near_panels():
    targets, q1, q2, _ = _few_panels()
    panels.panels_near_points(targets, q1, q2, 0.1)


def _block_rows():
    _, q1, q2, _ = _few_panels()
    colloc = 0.5 * (q1 + q2) + np.array([0.0, 0.01])
    group = np.zeros(q1.shape[0], dtype=np.int64)
    group[4:] = 1
    doublet = np.zeros((q1.shape[0], q1.shape[0]))
    panels.update_panel_potential_rows(colloc, q1, q2, group, doublet, doublet.copy(), 0,
                                       q1.shape[0])


# The kernels that may be made ahead, by name: (the compiled kernel a run
# calls, a call that compiles the version a run calls), in the order a
# run first needs them.
KERNELS = {
    "body_tree": (tree._walk_tree_serial, _body_tree),  # the roll-up's body terms
    "doublet_tree": (tree.doublet_potential_tree, _doublet_tree),  # the wake on the body
    # The frozen wake on a coupled step's body, past dispatch.DOUBLET_FMM_PAIRS
    # (walked in one thread: a body's collocation points, fmm.serial_fmm).
    "doublet_gradient_fmm": (fmm.doublet_potential_gradient_fmm_in_order_serial,
                             _doublet_gradient_fmm),
    # The wake on a rigid step's body, past the same size.
    "doublet_fmm_in_order": (fmm.doublet_potential_fmm_in_order_serial, _doublet_fmm_in_order),
    "cut_search": (panels.panels_across_loop, _cut_search),  # the wake's cut across the body
    "wake_direct": (vortices.vortex_velocity_direct, _wake_direct),  # the wake's gradient
}


# The kernels a run compiles itself while it waits (:func:`wait_for`), by
# name: (the kernel, a call that compiles the version a run calls), in the
# order a run first needs them.
FILL_INS = {
    "wake_self": (vortices.vortex_self_velocity_serial, _wake_self),  # the roll-up's own sum
    "near_panels": (panels.panels_near_points, _near_panels),  # a hinged body's near wake
    "block_rows": (panels.update_panel_potential_rows, _block_rows),  # a hinged body's blocks
    "doublet_tree": (tree.doublet_potential_tree, _doublet_tree),  # the wake on the body
    "wake_direct": (vortices.vortex_velocity_direct, _wake_direct),  # the wake's gradient
    "cut_search": (panels.panels_across_loop, _cut_search),  # the wake's cut across the body
}


def register_fill_in(name: str, kernel, call) -> None:
    """Add a kernel of a package above this one (``kernel``, compiled by
    ``call()`` in the version a run calls) to :data:`FILL_INS` as
    ``name``: the structure's sub-step kernel registers itself so."""
    FILL_INS[name] = (kernel, call)


# The second process, and the index files [path] of the kernels still to
# be waited for, by kernel.
_process: subprocess.Popen | None = None
_pending: dict[int, Path] = {}
# The fill-ins still to compile while waiting (names of FILL_INS).
_fill_ins: list[str] = []
_POLL_SECONDS = 0.02
# FLEXFIN_COMPILE_AHEAD=0 keeps everything in the run's own process (a
# machine whose second core is someone else's).
SWITCH = "FLEXFIN_COMPILE_AHEAD"


def index_path(kernel) -> Path | None:
    """Where numba's cache keeps ``kernel``'s index (written when a
    compiled version is saved), or None without numba's private attributes."""
    try:
        return Path(kernel._cache._cache_file._index_path)
    except (AttributeError, TypeError):
        return None


def start(names, fill_ins=()) -> bool:
    """Start compiling the uncached kernels ``names`` (keys of
    :data:`KERNELS`, in that order) in a second process, and note the
    uncached ``fill_ins`` (keys of :data:`FILL_INS`; a name not registered,
    or a kernel among ``names``, is left out) for the run to compile while
    it waits; True when it was started (False: all cached, already started,
    or their cache paths unknown)."""
    global _process
    if _process is not None or os.environ.get(SWITCH, "1") == "0":
        return False
    paths = {name: index_path(KERNELS[name][0]) for name in names}
    missing = [name for name, path in paths.items() if path is not None and not path.exists()]
    if not missing:
        return False
    _process = subprocess.Popen(
        [sys.executable, "-c", "import sys; from flexfin.kernels.compile_ahead import "
         "compile_kernels; compile_kernels(sys.argv[1:])", *missing],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _pending.update({id(KERNELS[name][0]): paths[name] for name in missing})
    # a fill-in that the second process makes is waited for, not compiled twice
    _fill_ins[:] = [name for name in fill_ins if name in FILL_INS
                    and id(FILL_INS[name][0]) not in _pending and _uncached(FILL_INS[name][0])]
    atexit.register(stop)
    return True


def _uncached(kernel) -> bool:
    """True when ``kernel`` has no compiled version in this process and
    none in the cache."""
    path = index_path(kernel)
    return not kernel.signatures and path is not None and not path.exists()


def _fill_in() -> bool:
    """Compile the next fill-in a run has not compiled yet; False when none
    is left."""
    while _fill_ins:
        kernel, call = FILL_INS[_fill_ins.pop(0)]
        if not kernel.signatures:
            call()
            return True
    return False


def wait_for(kernel) -> None:
    """Before ``kernel``'s first call: wait until the second process has
    cached it (or has ended); at once when nothing is pending for it."""
    if not _pending:
        return
    path = _pending.pop(id(kernel), None)
    if path is None or _process is None:
        return
    while not path.exists() and _process.poll() is None:
        if not _fill_in():
            time.sleep(_POLL_SECONDS)


def stop() -> None:
    """End the second process if it still runs (a run that is over needs
    nothing more; what it had cached stays cached)."""
    global _process
    _pending.clear()
    _fill_ins.clear()
    if _process is not None and _process.poll() is None:
        _process.terminate()
        _process.wait()
    _process = None


def compile_kernels(names) -> None:
    """The second process: compile the kernels ``names`` (keys of
    :data:`KERNELS`) one after the other, each by one call on a few panels."""
    for name in names:
        KERNELS[name][1]()

