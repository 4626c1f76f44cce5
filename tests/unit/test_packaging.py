"""The wheel: what it carries, and that flexfin works from it outside the checkout.

`flexfin figures` and `flexfin validate` read their base cases from the
examples folder; a wheel carries the repository's top-level ``examples/``
as ``flexfin/examples`` (pyproject.toml, hatch force-include). The fast
tests build the wheel once (about a second, no network: hatchling comes with
the ``test`` extra), check its file list against the checkout byte for byte,
and import flexfin from the wheel's files in a folder outside the checkout.
The slow test runs ``flexfin validate --quick`` from those files.
"""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

# The wheel and its unpacked files (module-scoped fixtures) are made once: the
# module runs in one xdist worker (--dist loadgroup).
pytestmark = pytest.mark.xdist_group("packaging-wheel")

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
SOURCE = ROOT / "src" / "flexfin"


def _tracked(folder: Path) -> list[Path]:
    """The files under ``folder`` that git does not ignore (what the build packs;
    all files when not a git checkout)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard",
                              str(folder)], cwd=ROOT, check=True,
                             capture_output=True, text=True).stdout
        files = [ROOT / name for name in out.split("\0") if name]
    except (OSError, subprocess.CalledProcessError):
        files = []
    # Outside git (an unpacked sdist) every file counts.
    return files or sorted(p for p in folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """flexfin's wheel, built from this checkout without build isolation."""
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "--quiet", "-w", str(out), str(ROOT)], check=True, capture_output=True)
    (built,) = out.glob("flexfin-*.whl")
    return built


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """The wheel's files unpacked into a folder (a ``pip install --target``)."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--quiet",
                    "--target", str(target), str(wheel)], check=True, capture_output=True)
    return target


def _run_from(installed: Path, cwd: Path, *args: str, timeout: float = 120) -> str:
    """Run ``python args`` with the installed files first on sys.path, in ``cwd``."""
    env = {**os.environ, "PYTHONPATH": str(installed)}
    done = subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    return done.stdout


def test_the_wheel_carries_the_examples_byte_for_byte(wheel):
    with zipfile.ZipFile(wheel) as zf:
        packed = {name: zf.read(name) for name in zf.namelist()
                  if name.startswith("flexfin/examples/")}
    expected = {f"flexfin/examples/{p.relative_to(EXAMPLES).as_posix()}": p.read_bytes()
                for p in _tracked(EXAMPLES)}
    assert "flexfin/examples/one_hinge.toml" in expected
    assert sorted(packed) == sorted(expected)
    assert all(packed[name] == expected[name] for name in expected)


def test_the_wheel_carries_every_module_and_the_metadata(wheel):
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        entry_points = next(zf.read(n).decode() for n in names if n.endswith("entry_points.txt"))
    modules = {f"flexfin/{p.relative_to(SOURCE).as_posix()}" for p in _tracked(SOURCE)
               if p.suffix == ".py"}
    assert modules and modules <= names
    assert "flexfin/py.typed" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert "flexfin = flexfin.cli:app" in entry_points
    # Nothing built on this machine travels: numba caches, bytecode.
    assert not [n for n in names if "__pycache__" in n or n.endswith((".nbi", ".nbc", ".pyc"))]


def test_the_installed_package_finds_its_examples_outside_the_checkout(installed, tmp_path):
    script = (
        "import flexfin, flexfin.studies.runner as s\n"
        "from flexfin.sweep import load_sweep\n"
        "ex = s.examples_dir()\n"
        "print(flexfin.__file__); print(ex)\n"
        "case = flexfin.load_case(ex / 'one_hinge.toml')\n"
        "assert [h.position for h in case.hinges] == [0.4], case.hinges\n"
        "for name in ('paper_one_hinge.toml', 'paper_two_hinges.toml'):\n"
        "    load_sweep(ex / name)\n")
    lines = _run_from(installed, tmp_path, "-c", script).split()
    assert Path(lines[0]).resolve() == (installed / "flexfin" / "__init__.py").resolve()
    assert Path(lines[1]) == (installed / "flexfin" / "examples").resolve()


def test_the_installed_command_runs_outside_the_checkout(installed, tmp_path):
    out = _run_from(installed, tmp_path, "-m", "flexfin", "validate", "--help")
    assert "validation_report.md" in out


@pytest.mark.slow
def test_validate_quick_runs_from_the_installed_wheel(installed, tmp_path):
    """About 40 s on 2 shared cores (the numba kernels compile afresh)."""
    _run_from(installed, tmp_path, "-m", "flexfin", "validate", "--quick", "-o", "report",
              "--workers", "0", timeout=900)
    report = (tmp_path / "report" / "validation_report.md").read_text()
    assert "Garrick" in report
