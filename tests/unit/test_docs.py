"""The documentation site (mkdocs.yml): it builds with ``mkdocs build
--strict`` (no warning: broken links, anchors or nav entries, docstrings
mkdocstrings cannot read), and every page of docs/ is in its nav."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _hooks():
    """mkdocs_hooks.py, imported from the repository root."""
    spec = importlib.util.spec_from_file_location("mkdocs_hooks", ROOT / "mkdocs_hooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_pages_left_out_of_the_nav_are_found(tmp_path):
    for name in ("index.md", "a.md", "new.md", "tutorials/t.md", "tutorials/u.md"):
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_text("# x\n")
    nav = [{"Home": "index.md"}, {"Group": [{"A": "a.md"}, "tutorials/t.md"]}]
    hooks = _hooks()
    assert hooks.unlisted_pages(tmp_path, nav) == ["new.md", "tutorials/u.md"]
    config = hooks.on_config({"docs_dir": str(tmp_path), "nav": nav})
    assert config["nav"][-1] == {"More": ["new.md", "tutorials/u.md"]}
    assert hooks.unlisted_pages(tmp_path, config["nav"]) == []


def test_rst_roles_become_code():
    convert = _hooks().rst_roles_to_markdown
    assert convert("see :class:`flexfin.case.Case` and :func:`~flexfin.simulation.loop.simulate`") \
        == "see `flexfin.case.Case` and `simulate`"
    assert convert("keys :data:`METRIC_KEYS`; :py:meth:`Result.to_netcdf`") \
        == "keys `METRIC_KEYS`; `Result.to_netcdf`"
    assert convert("``literal`` and `code` stay") == "``literal`` and `code` stay"


def test_the_site_builds_strict_with_every_page(tmp_path):
    pytest.importorskip("mkdocs", reason="the docs extra: pip install -e '.[docs]'")
    pytest.importorskip("mkdocstrings_handlers.python", reason="the docs extra")
    site = tmp_path / "site"
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet",
                           "-f", str(ROOT / "mkdocs.yml"), "-d", str(site)],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    pages = sorted(p.relative_to(ROOT / "docs").with_suffix(".html").as_posix()
                   for p in (ROOT / "docs").rglob("*.md"))
    built = {p.relative_to(site).as_posix() for p in site.rglob("*.html")}
    assert set(pages) <= built
    index = (site / "index.html").read_text()
    # Every page is reachable from the nav of the home page.
    assert all(f'href="{page}"' in index for page in pages if page != "index.html"), pages
    api = (site / "api.html").read_text()
    # The API reference holds the public functions, from their docstrings,
    # with the roles of the docstrings rewritten.
    for name in ("flexfin.case.load_case", "flexfin.simulation.loop.simulate",
                 "flexfin.sweep.run_sweep", "flexfin.results.result.Result"):
        assert f'id="{name}"' in api, name
    assert ":class:`" not in api and ":func:`" not in api
