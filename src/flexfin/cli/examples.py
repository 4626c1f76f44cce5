"""``flexfin examples``: the example cases, sweeps and scripts that come
with flexfin (the wheel carries them as ``flexfin/examples``)."""

from __future__ import annotations

import ast
import shutil
from pathlib import Path
from typing import Annotated, Optional

import typer

from flexfin.cli.app import app
from flexfin.cli.common import EXIT_OUTPUT, fail
from flexfin.cli.outputs import check_output_folder

EXAMPLE_SUFFIXES = (".toml", ".py")


def bundled_examples() -> list[Path]:
    """The example files (TOML cases, sweeps, optimizations; Python
    scripts), sorted by name."""
    from flexfin.studies.runner import examples_dir

    folder = examples_dir()
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix in EXAMPLE_SUFFIXES)


def first_comment(path: Path) -> str:
    """What the file says it is: a TOML file's first comment line, a
    script's docstring's first line ("" if it has neither)."""
    text = path.read_text(encoding="utf-8")
    if path.suffix == ".py":
        try:
            doc = ast.get_docstring(ast.parse(text)) or ""
        except SyntaxError:
            doc = ""
        return doc.strip().splitlines()[0].strip() if doc.strip() else ""
    for line in text.splitlines():
        if line.startswith("#"):
            return line.lstrip("#").strip()
    return ""


@app.command()
def examples(
    folder: Annotated[Optional[Path], typer.Argument(
        help="Copy the examples into this folder (made if missing); leave out to list them.",
        show_default=False)] = None,
    force: Annotated[bool, typer.Option(
        "--force", help="Replace files of the same name in FOLDER.")] = False,
) -> None:
    """List the bundled examples, or copy them into FOLDER.

    Each line: the file and its first comment line. Run a case with
    `flexfin run FILE`, a sweep with `flexfin sweep FILE`, an optimization
    with `flexfin optimize FILE`. A copy keeps files already in FOLDER
    unless --force.
    """
    files = bundled_examples()
    if folder is None:
        width = max(len(p.name) for p in files)
        for path in files:
            typer.echo(f"{path.name:<{width}}  {first_comment(path)}".rstrip())
        typer.echo(f"({len(files)} files in {files[0].parent}; "
                   "`flexfin examples DIR` copies them into DIR)")
        return
    check_output_folder(folder, "FOLDER")
    copied, kept = 0, []
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for path in files:
            target = folder / path.name
            if target.exists() and not force:
                kept.append(path.name)
                continue
            shutil.copyfile(path, target)
            copied += 1
    except OSError as err:
        from flexfin.sweep.errors import write_error_text

        fail(f"error: cannot copy the examples into {folder}: {write_error_text(err)}",
             EXIT_OUTPUT)
    typer.echo(f"{copied} example files copied into {folder}"
               + (f"; {len(kept)} kept as they were (--force replaces them)" if kept else ""),
               err=True)
