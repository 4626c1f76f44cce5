"""The typer application and its global options."""

from __future__ import annotations

from typing import Annotated, Optional

import typer

from flexfin._version import __version__

app = typer.Typer(
    name="flexfin",
    help="Flexible fish-fin-like foils: 2D boundary element method with hinged elements.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"flexfin {__version__}")
        raise typer.Exit()


@app.callback()
def main_options(
    version: Annotated[Optional[bool], typer.Option(
        "--version", callback=_version, is_eager=True,
        help="Show the flexfin version and exit.")] = None,
) -> None:
    """Flexible fish-fin-like foils: 2D boundary element method with hinged elements."""
