"""The tutorials of docs/tutorials run as written: each page's ```python
blocks are executed in order as one script, in a fresh folder, and what
they computed is checked against the physics the page states."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

TUTORIALS = Path(__file__).resolve().parents[2] / "docs" / "tutorials"
_BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def python_blocks(page: Path) -> list[str]:
    """The ```python code blocks of a Markdown page, in order."""
    return _BLOCK.findall(page.read_text())


def run_tutorial(name: str, folder: Path, monkeypatch) -> dict:
    """Execute the tutorial's blocks in ``folder``; return their namespace."""
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.chdir(folder)
    namespace: dict = {"__name__": f"tutorial_{name}"}
    blocks = python_blocks(TUTORIALS / f"{name}.md")
    assert len(blocks) >= 4, f"{name}.md: expected its code blocks"
    for i, block in enumerate(blocks):
        exec(compile(block, f"{name}.md[block {i}]", "exec"), namespace)
    return namespace


def test_every_tutorial_page_has_a_test():
    pages = sorted(p.stem for p in TUTORIALS.glob("*.md"))
    assert pages == ["dask_sweep", "first_foil"]


def test_first_flexible_foil(tmp_path, monkeypatch):
    ns = run_tutorial("first_foil", tmp_path, monkeypatch)
    m, rigid = ns["m"], ns["rigid"].metrics
    # The rigid foil's three powers are one power (only the driven element moves).
    assert rigid["Cp_fluid"] == pytest.approx(rigid["Cp"], rel=1e-9)
    assert rigid["Cp_actuator"] == pytest.approx(rigid["Cp"], rel=1e-9)
    # Its TE moves 2 c sin(theta_0): A* = 1 (to the 50 steps' sampling of the peak).
    assert rigid["A_star"] == pytest.approx(1.0, abs=0.01)
    # Near resonance the hinge amplifies the tail's swing and the thrust
    # (the page says about 1.5 and two thirds).
    assert 1.3 < m["A_star"] < 1.7 and 1.4 < m["Ct"] / rigid["Ct"] < 1.9
    # Undamped: the actuator's power goes into the fluid (equal once
    # periodic; four coarse cycles: to 1 %), and the paper's Cp leaves out
    # the power through the passive element's inertia (Cp < Cp_actuator).
    assert m["Cp_damping"] == 0.0
    assert m["Cp_actuator"] == pytest.approx(m["Cp_fluid"], rel=0.01)
    assert m["Cp"] < 0.99 * m["Cp_actuator"]
    assert m["eta"] == pytest.approx(m["Ct"] / m["Cp"], rel=1e-12)
    # The figure and the file, written where the page says.
    assert (tmp_path / "first_foil.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert ns["fig"].axes
    again = ns["again"]
    assert again.metrics == ns["result"].metrics
    assert again.dataset["time"].attrs["units"] == "s"
    assert again.dataset["time"].size == ns["result"].info["steps"]


def test_a_sweep_on_a_dask_cluster(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    try:
        ns = run_tutorial("dask_sweep", tmp_path, monkeypatch)
    finally:
        # A block that failed must not leave the cluster's processes behind.
        cluster = locals().get("ns", {}).get("cluster")
        if cluster is not None:
            cluster.close()
    ds, again, later = ns["ds"], ns["again"], ns["later"]
    assert ds.sizes == {"lambda": 2, "pi_k": 2}
    assert (ds["status"] == "done").all()
    assert ns["same"] is True and bool((later["Ct"] == ds["Ct"]).all())
    assert len(list((tmp_path / "out" / "quick_sweep").glob("case-*.nc"))) == 4
    # A case on the cluster is the case run here: the same numbers to
    # round-off (the solver is deterministic; only the process differs).
    import flexfin
    from flexfin.studies.runner import examples_dir

    case = flexfin.load_case(examples_dir() / "one_hinge.toml").with_updates({
        "foil.panels": 40, "solver.steps_per_cycle": 20, "solver.max_cycles": 2,
        "solver.min_cycles": 1, "hinge[0].position": 0.6, "hinge[0].pi_k": 0.5})
    here = flexfin.simulate(case, progress=False).metrics
    there = ds.sel(**{"lambda": 0.6, "pi_k": 0.5})
    for key in ("Ct", "Cp", "Cp_actuator", "A_star"):
        assert float(there[key]) == pytest.approx(here[key], rel=1e-9, abs=1e-12), key
