"""``flexfin warmup``: compile (and cache) the kernels that a rigid and a
flexible run need, and the one-line notice a run prints while numba
compiles them for the first time.

Numba compiles flexfin's kernels at their first call and keeps them in its
on-disk cache (``kernels/jit_cache.py``); the first run of an install
therefore spends most of its time compiling (measured on a 2-core machine
under load: 31 s of compiling in a 33-s first rigid run, 3.7 s for the same
run warm).  ``make install`` calls this command so that the first run a
user makes finds the cache built.  The kernels are compiled by running the
bundled rigid and one-hinge examples for three cycles (enough vortices,
450, that the runs cross the sizes at which the direct sums switch to
their two-thread kernels), then the boundary layer's marches (skin
friction), and, in a second process meanwhile, the FMM of the wake's
potential and gradient on a hinged body, which a run twice the one-hinge
example's length reaches: the full examples then compile nothing more.
"""

from __future__ import annotations

import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Annotated

import typer

from flexfin.cli.app import app

# The examples whose kernels are compiled, and the cycles each is run for.
WARMUP_CASES = ("baseline.toml", "one_hinge.toml")
WARMUP_CYCLES = 3
# The notice's estimate of a first run's compiling [s] (measured on 2
# cores, the body's tree walk and the wake's tree compiled on the second
# core: the rigid example 12-14 s in all, the one-hinge one 19-31 s).
COMPILE_SECONDS = (10, 30)
# The warmup's own estimate [s] (measured on a fresh clone, 2 idle cores:
# 28-38 s over days, the FMM compiled on the second core meanwhile).
WARMUP_SECONDS = 35


def kernels_cached() -> bool:
    """True when numba's cache holds the kernel every run calls first (the
    body's tree walk), read from numba's own index path: a cheap test of a
    warm cache (a file's presence).  True as well when numba's private
    cache attributes are not there to ask (then no notice is printed)."""
    try:
        from flexfin.kernels.tree import _walk_tree_serial

        return Path(_walk_tree_serial._cache._cache_file._index_path).exists()
    except (AttributeError, ImportError, OSError, TypeError):
        return True


def compile_notice() -> str | None:
    """The line to print on stderr before a run whose kernels are not yet
    compiled, or None when the cache is warm."""
    if kernels_cached():
        return None
    low, high = COMPILE_SECONDS
    return (f"compiling flexfin's kernels once ({low}-{high} s on 2 cores; "
            "cached for later runs, `flexfin warmup` does it ahead) ...")


def warm_kernels(echo=None) -> float:
    """Run each of :data:`WARMUP_CASES` for :data:`WARMUP_CYCLES` cycles
    (no output); returns the wall time [s].  ``echo`` (a callable taking a
    line) reports each case."""
    from flexfin.case import load_case
    from flexfin.errors import NotPeriodicWarning
    from flexfin.fluid.boundary_layer import compile_kernels
    from flexfin.simulation.loop import simulate
    from flexfin.studies.runner import examples_dir

    start = time.perf_counter()
    # The second core compiles the late kernel meanwhile (its own cache file).
    late = subprocess.Popen([sys.executable, "-c", "from flexfin.kernels.compile_ahead import "
                             "compile_kernels; compile_kernels(['doublet_gradient_fmm'])"])
    for name in WARMUP_CASES:
        case = load_case(examples_dir() / name).with_updates(
            {"solver.min_cycles": WARMUP_CYCLES, "solver.max_cycles": WARMUP_CYCLES})
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotPeriodicWarning)
            simulate(case, progress=False)
        if echo is not None:
            echo(f"  {name}: {time.perf_counter() - t0:.1f} s")
    t0 = time.perf_counter()
    compile_kernels()
    if echo is not None:
        echo(f"  the boundary layer ([solver] skin_friction): {time.perf_counter() - t0:.1f} s")
    if late.wait() != 0 and echo is not None:
        echo("  the wake's gradient FMM was not compiled: a run compiles it when it needs it")
    elif echo is not None:
        echo(f"  the wake's gradient FMM: done at {time.perf_counter() - start:.1f} s")
    return time.perf_counter() - start


def ahead_for(case) -> tuple[str, ...]:
    """The kernels (``kernels.compile_ahead.KERNELS``) that a cold run of
    ``case`` compiles on the second core: the body's tree walk, which
    every run calls at its first roll-up (the largest kernel; the run
    compiles its later ones meanwhile, :func:`fill_ins_for`), and, when the
    run may grow past ``dispatch.DOUBLET_FMM_PAIRS`` (target, panel) pairs,
    the FMM of the wake on the body (the gradient's for a coupled body,
    the potential's for a rigid one)."""
    from flexfin.kernels.dispatch import DOUBLET_FMM_PAIRS

    solver = case.solver
    # "auto" panels: chosen at the run's start, at least the examples' 150.
    per_body = case.foil.panels if isinstance(case.foil.panels, int) else 150
    panels = per_body * max(1, len(case.body))
    wake_panels = solver.steps_per_cycle * solver.max_cycles * max(1, len(case.body))
    coupled = _coupled(case)
    if panels * wake_panels < DOUBLET_FMM_PAIRS:
        # A coupled body compiles its structure and its blocks meanwhile:
        # the wake's tree, the cut's search and the wake's direct gradient,
        # which it needs next, even out the two cores' shares (the run
        # compiles its chain's sub-step while it waits for the last;
        # several bodies take the wake's vectorized tree instead).
        if coupled and len(case.body) <= 1:
            return ("body_tree", "doublet_tree", "cut_search", "wake_direct")
        return ("body_tree",)
    # With the FMM (~15 s of compiling) the second process has the longer
    # share: the wake's tree stays with the run (a fill-in).
    return ("body_tree", "doublet_gradient_fmm" if coupled else "doublet_fmm_in_order")


def _coupled(case) -> bool:
    """True when a run of ``case`` couples a structure to the flow."""
    return bool(case.hinge or case.beam or any(b.hinge for b in case.body))


def compile_ahead(case) -> bool:
    """On a cold cache, start compiling ``case``'s later kernels on the
    second core (:func:`ahead_for`); True when started."""
    from flexfin.kernels import compile_ahead as ahead

    return ahead.start(ahead_for(case), fill_ins_for(case))


def fill_ins_for(case) -> tuple[str, ...]:
    """The kernels (``kernels.compile_ahead.FILL_INS``) that a cold run of
    ``case`` compiles itself while it waits for the second process: the
    wake's sums and searches every run calls, and a hinged body's blocks."""
    import flexfin.structure.chain  # noqa: F401  (registers the chain's fill-in)

    own = ("wake_self", "near_panels", "block_rows") if _coupled(case) else ("wake_self",)
    if case.hinge or any(b.hinge for b in case.body):
        own += ("chain_step",)  # a hinged chain's plain sub-steps (a beam's go by BDF2)
    # a kernel that the second process makes (ahead_for) is left out at start
    return own + ("wake_direct", "doublet_tree", "cut_search")


@app.command()
def warmup(
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print nothing.")] = False,
) -> None:
    """Compile and cache the kernels of a rigid and a flexible run (once
    after an install: the first run then starts at once; a warm cache
    takes a few seconds)."""
    echo = None if quiet else (lambda line: typer.echo(line, err=True))
    if echo is not None:
        cold = not kernels_cached()
        echo("compiling flexfin's kernels (about "
             f"{WARMUP_SECONDS} s on 2 cores) ..." if cold else
             "flexfin's kernels are cached; checking them ...")
    seconds = warm_kernels(echo)
    if echo is not None:
        echo(f"kernels ready ({seconds:.1f} s)")
