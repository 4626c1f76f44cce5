"""The typer application and its global options."""

from __future__ import annotations

from typing import Annotated, Optional

import click
import typer
from typer.core import TyperGroup

from flexfin._version import __version__

# The order of `flexfin --help`: the command a newcomer needs first, then the
# others from one run to many; a command not named here comes last.
COMMAND_ORDER = ("run", "linear", "modes", "sweep", "optimize", "figures", "validate",
                 "animate", "examples")


class OrderedGroup(TyperGroup):
    """The flexfin group: lists its commands in :data:`COMMAND_ORDER`."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        names = list(self.commands)
        rank = {name: i for i, name in enumerate(COMMAND_ORDER)}
        return sorted(names, key=lambda name: (rank.get(name, len(rank)), names.index(name)))


# rich_markup_mode=None: click's plain help. Rich's markup would eat every
# "[deg]" or "[beam]" of the help text as a style tag and label plain flags
# "<bool>"; the plain help keeps the brackets and shows flags as flags.
app = typer.Typer(
    name="flexfin",
    cls=OrderedGroup,
    help="Flexible fish-fin-like foils: 2D boundary element method with hinged elements.",
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_show_locals=False,
    rich_markup_mode=None,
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
