"""A rigid foil's solve by products (flexfin.fluid.rigid_solve): the source term
from its three-vector span, and whole runs that take the span at every
step and agree with the products."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexfin.case import load_case
from flexfin.fluid import rigid_solve
from flexfin.fluid.rigid_solve import RigidSolve
from flexfin.foil.body import body_state, make_layout
from flexfin.foil.geometry import build_foil
from flexfin.kernels import panel_potential_matrices
from flexfin.simulation.loop import Simulation

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _foil(angle=0.3, rate=-1.7, le=(0.2, -0.05), le_vel=(0.4, 0.9)):
    geometry = build_foil(1.0, "naca0012", 0.12, 120)
    layout = make_layout(geometry, 0.01)
    body = body_state(layout, np.array(le), np.array(le_vel), np.array([angle]),
                      np.array([rate]))
    doublet, source = panel_potential_matrices(body.colloc, body.nodes[:-1], body.nodes[1:])
    return layout, body, doublet, source


def test_a_rigid_motions_sources_take_the_span_at_any_pose():
    """Built at one pose, the span holds sigma = n . (v - U) of another pose
    and motion: D^-1 S sigma from the (N, 3) response equals the products
    to rounding (1e-12 of its size)."""
    layout, body0, doublet, source = _foil(angle=0.0, rate=0.0, le=(0.0, 0.0), le_vel=(0.0, 0.0))
    solve = RigidSolve(doublet, source, body0.normal, body0.mid, speed=1.0)
    body = body_state(layout, np.array([-0.3, 0.12]), np.array([0.5, -1.1]), np.array([0.41]),
                      np.array([2.3]))
    sigma = np.einsum("ij,ij->i", body.normal, body.panel_vel - np.array([1.0, 0.0]))
    exact = solve.inverse @ (source @ sigma)
    np.testing.assert_allclose(solve.source_response(sigma), exact,
                               atol=1e-12 * np.max(np.abs(exact)))
    assert solve.off_span == 0


def test_sources_off_the_span_are_taken_by_products():
    _, body, doublet, source = _foil()
    solve = RigidSolve(doublet, source, body.normal, body.mid, speed=1.0)
    sigma = np.sin(np.arange(body.normal.shape[0]) * 0.37)  # no rigid motion gives this
    np.testing.assert_array_equal(solve.source_response(sigma),
                                  solve.inverse @ (source @ sigma))
    assert solve.off_span == 1


@pytest.mark.parametrize("which, rel", [("rigid", 1e-9), ("leading_edge_hinge", 1e-7)])
def test_whole_runs_take_the_span_and_agree_with_the_products(which, rel, monkeypatch):
    """The baseline foil, and a foil hinged at its leading edge (one passive
    element: its matrix is constant too), over one cycle: every solve
    takes the span (none off it), and the run agrees with the one whose
    source term is the product D^-1 (S sigma) at every step: Ct, Cp to
    1e-9 relative for the rigid foil (rounding carried through the
    roll-up), 1e-7 for the hinged one, whose coupling iterations stop at
    their tolerance, so that a rounding-level change moves its loads by
    up to that (measured 5.4e-9 in Ct)."""
    if which == "rigid":
        case = load_case(EXAMPLES / "baseline.toml")
    else:
        case = load_case(EXAMPLES / "one_hinge.toml").with_updates({"hinge[0].position": 0.0})
    case = case.with_updates({"foil.panels": 80, "solver.steps_per_cycle": 60,
                              "solver.min_cycles": 1, "solver.max_cycles": 1})
    sim = Simulation(case)
    fast = sim.run(progress=False)
    assert sim.fluid.rigid and sim.fluid._rigid.off_span == 0

    monkeypatch.setattr(rigid_solve, "SPAN_TOL", -1.0)  # every sigma "off the span"
    sim = Simulation(case)
    slow = sim.run(progress=False)
    assert sim.fluid._rigid.off_span >= fast.info["steps"]
    for name in ("Ct", "Cp"):
        assert fast.metrics[name] == pytest.approx(slow.metrics[name], rel=rel)
