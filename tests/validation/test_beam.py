"""Graded flexibility (flexfin.structure.beam): the hinge chain converges to the
continuous Euler-Bernoulli cantilever at second order in the hinge spacing.

References: clamped-free beam eigenvalues beta_n L = 1.8751, 4.6941, 7.8548
(omega_n = (beta_n L)^2 sqrt(EI / (m L^4))); static tip deflection under a
uniform load q, w = q L^4 / (8 EI); for a graded EI(x), the exact
w = int_0^L M(x) (L - x) / EI(x) dx with M = q (L - x)^2 / 2 (quadrature).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from flexfin.structure.beam import (
    StiffnessProfile,
    equivalent_pi_k,
    hinge_positions,
    hinge_shares,
    hinge_stiffnesses,
    uniform_mass_properties,
)
from flexfin.structure.chain import Chain

# Compiles chain-solve and dense-solve kernels that `flexfin warmup` leaves
# out. All such tests run in one xdist worker (--dist loadgroup): each
# kernel then compiles once, not in both workers at the same time.
pytestmark = pytest.mark.xdist_group("numba-chain")

CHORD, EI, MASS = 0.1, 1.0e-3, 0.5   # m, N m^2, kg/m^2
BETA_L = np.array([1.8751040687, 4.6940911330, 7.8547574382])
NS = (4, 8, 16, 32, 64)


def plate_chain(n: int, spacing: str = "uniform", profile=StiffnessProfile()) -> Chain:
    """A plate clamped at the LE (start = 0) as a chain of n hinges."""
    x = hinge_positions(0.0, n, spacing)
    lengths = np.diff(np.concatenate([[0.0], x, [1.0]])) * CHORD
    mass, static, inertia = uniform_mass_properties(lengths, MASS)
    stiffness = np.concatenate([[0.0], hinge_stiffnesses(x, CHORD, EI, profile)])
    return Chain(lengths=lengths, mass=mass, static=static, inertia=inertia,
                 stiffness=stiffness, damping=np.zeros(n + 1))


def tip_deflection(n: int, spacing: str, profile=StiffnessProfile(), q: float = 1.0) -> float:
    """Small tip deflection of the chain under a uniform load: each hinge
    turns by M(x_i) / k_i and swings everything behind it."""
    x = hinge_positions(0.0, n, spacing) * CHORD
    moment = 0.5 * q * (CHORD - x) ** 2
    k = hinge_stiffnesses(x / CHORD, CHORD, EI, profile)
    return float(np.sum(moment / k * (CHORD - x)))


def observed_order(errors) -> float:
    """Asymptotic order from the three finest chains (N = 16, 32, 64): the
    coarsest are not yet in the asymptotic range (cosine spacing, mode 3)."""
    errors = np.abs(np.asarray(errors))[-3:]
    return -float(np.polyfit(np.log(NS[-3:]), np.log(errors), 1)[0])


def test_hinges_share_the_flexible_chord():
    x = hinge_positions(0.3, 5, "cosine")
    assert x[0] == 0.3 and np.all(np.diff(x) > 0) and x[-1] < 1.0
    # With the free tip's half share (no hinge there: no moment), the
    # shares are the trapezoid weights of [start, 1].
    assert hinge_shares(x).sum() + 0.5 * (1.0 - x[-1]) == pytest.approx(1.0 - 0.3)


@pytest.mark.parametrize("spacing", ["uniform", "cosine"])
def test_vacuum_frequencies_converge_to_the_cantilever_at_second_order(spacing):
    exact = BETA_L**2 * np.sqrt(EI / (MASS * CHORD**4))
    errors = np.array([plate_chain(n, spacing).vacuum_frequencies()[:3] * 2 * np.pi / exact - 1
                       for n in NS])
    for mode in range(3):
        assert observed_order(errors[:, mode]) == pytest.approx(2.0, abs=0.15)
    limit = {"uniform": 1e-3, "cosine": 2e-3}[spacing]
    assert np.max(np.abs(errors[-1])) < limit   # N = 64


@pytest.mark.parametrize("spacing", ["uniform", "cosine"])
@pytest.mark.parametrize("profile", [StiffnessProfile(),
                                     StiffnessProfile("linear", tip_ratio=0.25),
                                     StiffnessProfile("table", table=((0.0, 1.0), (0.5, 0.6),
                                                                      (1.0, 0.4)))])
def test_the_static_tip_deflection_converges_at_second_order(spacing, profile):
    def integrand(x):
        return 0.5 * (CHORD - x) ** 3 / (EI * float(profile.ratio(x / CHORD)))

    exact = quad(integrand, 0.0, CHORD, points=[0.5 * CHORD], limit=200)[0]
    if profile.kind == "uniform":
        assert exact == pytest.approx(CHORD**4 / (8 * EI), rel=1e-12)
    errors = [tip_deflection(n, spacing, profile) / exact - 1 for n in NS]
    # A kink of the table's EI between hinges costs the order a little.
    assert observed_order(errors) == pytest.approx(2.0, abs=0.25)
    assert abs(errors[-1]) < 1e-3


def test_the_equivalent_pi_k_is_the_paper_s_for_a_cantilever_spring():
    """Pi_k of k = EI / ((1 - start) c) by Eq. 1 (corrected) equals the closed form."""
    rho, U, f, start = 1000.0, 0.1, 2.87, 0.2
    S = 0.5
    ei = S * rho * U**2 * CHORD**3
    k = ei / ((1 - start) * CHORD)
    pi_k = (1 - start) ** 2 * np.sqrt(rho * CHORD**4 * f**2 / k)
    assert equivalent_pi_k(S, f * CHORD / U, start) == pytest.approx(pi_k, rel=1e-12)
