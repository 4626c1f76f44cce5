"""The free wake: a sheet of constant-strength doublet panels shed from the
trailing edge, one per time step, whose end points move with the flow.

Storage runs from the oldest node (index 0, far downstream) to the node at
the trailing edge (index m - 1).  Panel k joins node k + 1 (its first end
point, nearer the trailing edge) to node k, so its normal points up for a
wake trailing in +x and its strength is the potential jump
phi(above) - phi(below).  The last panel, k = m - 2, touches the trailing
edge: it is the Kutta panel, whose strength the explicit Kutta condition
sets at each step, mu_K = mu_upper_TE - mu_lower_TE (zero vorticity at the
trailing edge).  All other panels are free and keep the strength they were
shed with (Kelvin's theorem: circulation is carried, never created).

The wake also keeps the k-d orders of its free nodes and of its free
panels (by mid-point) for the fast multipole sums (``kernels.fmm``): the
roll-up and the wake's velocity on the body sum the nodes' vortices, its
potential on the body the panels, and each order is made once a step, at
the step's first sum, for all of them (``KeptOrder``, keyed by the count;
measured in docs/performance.md, "Design decisions and their measured reasons").
Two things measured there were not kept: panels ordered as one of their
end nodes (one order for all: a stretched panel, up to 3.6 chords long in
a rolled-up wake, widens its node's cluster by its whole length; the
potential 4x slower), and an order kept from step to step with the new
node inserted next to its neighbour (each insertion moves the index
halving of the FMM's trees against the order's medians, and a shifted
boundary puts far-apart nodes into one cluster; slower than ordering
afresh).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class KeptOrder:
    """A k-d order (``kernels.fmm.kd_order``) of a wake's first
    ``order.size`` free nodes or panels, made at the first sum of a step."""

    order: np.ndarray  # (count,) a permutation of 0 .. count - 1


def _kept_order(kept: KeptOrder | None, count: int, points) -> KeptOrder:
    """``kept`` while it orders ``count`` elements (the wake has not grown
    since: the same step), else the k-d order of ``points()`` (count, 2).
    Any permutation gives the sums within the FMM's bound, so positions
    moved since the order was made (a coupled step's Kutta panel end)
    only cost a little speed."""
    if kept is not None and kept.order.size == count:
        return kept
    from flexfin.kernels.fmm import kd_order  # numba: not for a wake's plain uses

    return KeptOrder(kd_order(np.ascontiguousarray(points())))


@dataclass
class Wake:
    """Preallocated wake storage; ``n_nodes`` of ``capacity`` are in use."""

    nodes: np.ndarray  # (capacity, 2) [m]
    mu: np.ndarray  # (capacity - 1,) doublet strengths [m^2/s]
    n_nodes: int
    # Length [m] of the Kutta panel for the current step, or None before the
    # first shedding (then the starting node stays where it was put).
    kutta_length: float | None = None
    # The free nodes' and free panels' k-d orders of this step
    # (free_node_order, free_panel_order).
    node_order: KeptOrder | None = field(default=None, repr=False, compare=False)
    panel_order: KeptOrder | None = field(default=None, repr=False, compare=False)

    @classmethod
    def start(cls, capacity: int, first_free_node: np.ndarray, te: np.ndarray) -> "Wake":
        """A wake of one (Kutta) panel from ``te`` back to ``first_free_node``."""
        nodes = np.zeros((capacity, 2))
        nodes[0] = first_free_node
        nodes[1] = te
        return cls(nodes=nodes, mu=np.zeros(capacity - 1), n_nodes=2)

    # ---- views -----------------------------------------------------------
    def free_panels(self):
        """End points (q1, q2) and strengths of the free (non-Kutta) panels."""
        m = self.n_nodes
        return self.nodes[1:m - 1], self.nodes[0:m - 2], self.mu[0:m - 2]

    def kutta_panel(self):
        """End points (q1, q2) of the Kutta panel as (1, 2) arrays."""
        m = self.n_nodes
        return self.nodes[m - 1:m], self.nodes[m - 2:m - 1]

    def node_vortices(self) -> np.ndarray:
        """Circulation of the point vortex each node stands for [m^2/s]:
        +mu_k at the second end point of panel k, -mu_k at its first."""
        m = self.n_nodes
        gamma = np.zeros(m)
        gamma[: m - 1] += self.mu[: m - 1]
        gamma[1:] -= self.mu[: m - 1]
        return gamma

    def free_node_vortices(self):
        """Node positions and vortex strengths of the free panels alone
        (the Kutta panel left out): the velocity field whose potential is
        :meth:`free_panels`' potential."""
        m = self.n_nodes
        gamma = np.zeros(m - 1)
        gamma[: m - 2] += self.mu[: m - 2]
        gamma[1:] -= self.mu[: m - 2]
        return self.nodes[: m - 1], gamma

    def free_node_order(self) -> np.ndarray:
        """(m - 1,) the k-d order of the free nodes 0 .. m - 2 for the fast
        sums, made at the step's first call (module docstring)."""
        count = self.n_nodes - 1
        self.node_order = _kept_order(self.node_order, count, lambda: self.nodes[:count])
        return self.node_order.order

    def free_panel_order(self) -> np.ndarray:
        """(m - 2,) the k-d order of the free panels by mid-point, made at
        the step's first call (module docstring)."""
        count = self.n_nodes - 2
        self.panel_order = _kept_order(
            self.panel_order, count,
            lambda: 0.5 * (self.nodes[1:count + 1] + self.nodes[:count]))
        return self.panel_order.order

    def free_circulation(self) -> float:
        """Counterclockwise circulation of all shed (free) vorticity."""
        return float(np.sum(self.node_vortices()[: self.n_nodes - 1]))

    # ---- updates ---------------------------------------------------------
    def attach(self, te: np.ndarray, bisector: np.ndarray) -> None:
        """Move the wake's first node onto the trailing edge and, once the
        wake has shed, lay the Kutta panel along the trailing-edge bisector
        (unit vector, pointing downstream) with its length for this step.

        The Kutta panel is laid relative to the *current* trailing edge, not
        convected from the last one: a trailing edge that moves sideways
        faster than the flow leaves it would otherwise fold the panel back
        across the body."""
        m = self.n_nodes
        self.nodes[m - 1] = te
        if self.kutta_length is not None:
            self.nodes[m - 2] = te + self.kutta_length * bisector

    def set_kutta_strength(self, mu_k: float) -> None:
        self.mu[self.n_nodes - 2] = mu_k

    def convect(self, free_velocity: np.ndarray, kutta_length: float, dt: float) -> None:
        """Advance one step: move the free nodes with their velocities, free
        the trailing-edge node (its position is set by the next
        :meth:`attach`, ``kutta_length`` behind the trailing edge) and open a
        new Kutta panel there."""
        m = self.n_nodes
        if m + 1 > self.nodes.shape[0]:
            raise RuntimeError("wake capacity exceeded")
        self.nodes[: m - 1] += dt * free_velocity
        self.nodes[m] = self.nodes[m - 1]
        self.mu[m - 1] = 0.0
        self.n_nodes = m + 1
        self.kutta_length = kutta_length
