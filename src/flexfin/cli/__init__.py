"""The ``flexfin`` command line (typer).

Commands are thin: each loads its input, calls the library and reports. The
shared pieces (case loading, exit codes, JSON output) are module functions so
that later commands (``sweep``, ``figures``, ``validate``, ``animate``) reuse
them. The solver and plotting modules are imported inside the commands, so
``flexfin --version`` and case errors answer at once, without numba.

Exit codes: 0 success, 1 an output file could not be written, 2 a case the
user must fix (:class:`~flexfin.errors.CaseError`; also typer's usage
errors), 3 a simulation that stopped (:class:`~flexfin.errors.SimulationError`),
4 a Dask scheduler that cannot be reached (or dask.distributed not installed),
5 a ``validate`` check outside its tolerance, 130 interrupted. Outputs are
checked before the work starts (:mod:`flexfin.cli.outputs`).
"""

from flexfin.cli import examples, linear, optimize, run, studies, sweep, warmup  # noqa: E402,F401  (they register their commands)
from flexfin.cli.app import app

__all__ = ["app", "main"]


def main() -> None:
    """Entry point of ``python -m flexfin`` and ``python -m flexfin.cli``."""
    app(prog_name="flexfin")
