"""Compiled kernels of the panel method: potentials and velocities of
constant-strength source and doublet line panels, and of desingularized point
vortices.  Nothing else lives here: no state, no physics decisions.

Conventions (shared by every kernel)
------------------------------------
A panel runs from its first end point ``Q1`` to its second ``Q2``; its unit
tangent is ``t = (Q2 - Q1)/l`` and its unit normal is ``t`` turned by +90 deg,
``n = (-t_y, t_x)``.  For a body whose nodes run clockwise (lower surface from
the trailing edge to the leading edge, then the upper surface back) this
normal points out of the body.

Doublet panel of unit strength (potential jump ``phi(+n side) - phi(-n side)
= 1``, Katz & Plotkin 2001, Eq. 10.28 in a frame-free form)::

    phi_D(P) = theta / (2 pi),   theta = atan2(r1 x r2, r1 . r2),
    r1 = Q1 - P,  r2 = Q2 - P,

the signed angle the panel subtends at P (tends to +pi just on the +n side,
-pi just on the -n side).  Its velocity equals that of a point vortex of
circulation +1 at Q2 and -1 at Q1 (Katz & Plotkin Sec. 10.4.2).

Source panel of unit strength (per unit length; Katz & Plotkin Eq. 10.18),
with ``u_k = t . (Q_k - P)`` and ``y = n . (P - Q1)``::

    phi_S(P) = [u2 ln|r2| - u1 ln|r1| - (u2 - u1) + y theta] / (2 pi)
    v_S(P)   = [ln(|r1|/|r2|) t + theta n] / (2 pi).

Point vortex of circulation Gamma (counterclockwise) at X with a Rankine core
of radius eps (solid-body rotation inside, Krasny-style desingularization)::

    v(P) = Gamma / (2 pi) * (-(P - X)_y, (P - X)_x) / max(|P - X|, eps)^2.

Far field of panel sums (``source_velocity_sum``, ``doublet_potential_sum``)
--------------------------------------------------------------------------
In complex notation (z = x + i y) both panel kinds are logarithms:

    source, unit strength:  u - i v = conj(t) ln((z - Q1)/(z - Q2)) / (2 pi),
    doublet, unit strength: phi = Im ln((z - Q2)/(z - Q1)) / (2 pi)

(the same formulas as above: the imaginary part of the logarithm is theta).
For a cluster of panels inside the disc |zeta - z0| <= R and a target with
w = z - z0, |w| > R, with c_j = sigma_j conj(t_j) / (2 pi) (sources) or
c_j = -mu_j / (2 pi) (doublets),

    sum_j c_j ln((z - Q1_j)/(z - Q2_j)) = sum_{k>=1} B_k / w^k,
    B_k = (1/k) sum_j c_j [(Q2_j - z0)^k - (Q1_j - z0)^k],

and the tail after p terms is at most rho^p / (1 - rho) times
sum_j |c_j| l_j / |w|, rho = R / |w|.  The panels are grouped in a binary
tree of index ranges (consecutive panels of a body or a wake are neighbours);
a cluster is taken as its series only where rho < 1/2, with as many terms as
bring that bound, times (1 + rho), under 1e-16 (55 at rho = 1/2), so the
series equals the panel-by-panel sum to rounding (a few 1e-16 of
sum_j |strength_j| |influence_j|, better than the direct sum of far
panels).  Nearer targets see a cluster's panels one by one, with the exact
formulas above, so signs and jumps on and near the panels are untouched.

Modules
-------
``panels``: single panels and the influence matrices of the body;
``series``: the far-field series of panels and points about a cluster;
``tree``: the trees of clusters and the tree walks of panel sums;
``vortices``: sums of desingularized point vortices (direct; a wake on
itself taking each pair once; by a tree of clusters, exact, as a reference);
``fmm_expansions``: the fast multipole method's series (multipole, local,
their shifts) and the error bound of a far pair (``FMM_TOL``, relative to
the sum of the terms' sizes);
``fmm``: the fast multipole sums of sources at targets apart from them
(vortices, source panels, a wake panels' potential and gradient in one
pass), the k-d order of the sources (``kd_order``) and entry points that
take it from the caller (``*_in_order``);
``fmm_self``: the fast multipole sum of a wake's vortices on themselves,
and the roll-up's two sums (the wake on itself, the body on the wake) in
two shares, one per thread;
``dispatch``: the public sums, which pick the exact or the fast method by
the call's size (switches measured on real wakes);
``two_threads``: two shares of a sum at once, in the calling thread and
a worker thread (the fast sums' largest calls).

Implementation notes
--------------------
* ``panel_potential_matrices`` computes the logarithm at a node shared by
  consecutive panels once; ``vortex_velocity_direct`` loops over blocks of
  targets so that the compiler vectorizes the inner loop.  Both give the
  same bits as the plain loops.
* Every kernel runs in parallel (prange over targets) only when the work is
  large enough to pay for waking the threads; small calls (the Kutta panel's
  column, short wakes) run serially.  The fast sums (the FMM, the body's
  tree walks) split their large calls into two shares that two Python
  threads run with the one-thread kernels (``two_threads``), not in a
  parallel loop: a ``parallel=True`` kernel compiles everything it calls
  once more, and theirs took 59 s of a cold compile, against 4 s now.  Importing this module sets
  ``OMP_WAIT_POLICY=PASSIVE`` unless it is set already (reasons at the
  top of the code).
* Every kernel releases the GIL while it runs (``nogil=True``), so that a
  second Python thread can sum while the main thread computes
  (``flexfin.fluid.rollup``); the ``*_serial`` sums of ``dispatch`` open no
  parallel region, for that thread (numba's workqueue threading layer does
  not take parallel regions from two threads at once).
* Division by zero (a target on a vortex without core, a panel of zero
  length) gives inf or nan, as in numpy, rather than raising.
"""

import os

# Threads that wait for the next parallel loop sleep instead of spinning
# (read by the OpenMP runtime when numba first starts it).  On a machine
# that other work also keeps busy (several runs at once, a parameter sweep)
# spinning threads take the cores the working threads need, and a parallel
# loop of 1 ms can take 10 ms or more; asleep, they cost some microseconds
# to wake.  A value set by the user is kept.  (Before numba is imported.)
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from flexfin.kernels import jit_cache  # noqa: E402,F401  (a stale numba cache dropped before any kernel loads)
from flexfin.kernels.dispatch import (  # noqa: E402
                     body_velocity_near_sum,
                     body_velocity_sum,
                     doublet_potential_gradient_sum,
                     doublet_potential_sum,
                     refresh_panel_potentials,
                     rollup_sums,
                     source_velocity_sum,
                     vortex_self_sum,
                     vortex_self_sum_serial,
                     vortex_velocity_sum,
)
from flexfin.kernels.fmm import (  # noqa: E402
                     doublet_potential_fmm,
                     doublet_potential_fmm_in_order,
                     doublet_potential_gradient_fmm,
                     doublet_potential_gradient_fmm_in_order,
                     kd_order,
                     source_velocity_fmm,
                     vortex_velocity_fmm,
                     vortex_velocity_fmm_in_order,
)
from flexfin.kernels.fmm_expansions import FMM_TOL  # noqa: E402
from flexfin.kernels.fmm_self import (  # noqa: E402
                     rollup_velocity_fmm_in_order,
                     vortex_self_fmm,
                     vortex_self_fmm_in_order,
)
from flexfin.kernels.panels import (  # noqa: E402
                     TWO_PI,
                     doublet_potential_matrix,
                     fence_points,
                     mark_unmoved_panels,
                     panel_potential_matrices,
                     panels_across_loop,
                     panels_meeting_loop,
                     panels_near_points,
                     points_in_box,
                     radial_cut_sum,
                     update_panel_potential_rows,
                     update_panel_potentials,
)
from flexfin.kernels.tree import (  # noqa: E402
                     body_velocity_tree,
                     doublet_potential_tree,
                     source_velocity_tree,
)
from flexfin.kernels.vortices import (  # noqa: E402
                     vortex_self_velocity,
                     vortex_self_velocity_twin,
                     vortex_velocity_direct,
                     vortex_velocity_tree,
)

__all__ = ["TWO_PI", "doublet_potential_matrix", "panel_potential_matrices",
           "update_panel_potentials", "update_panel_potential_rows", "refresh_panel_potentials",
           "doublet_potential_sum",
           "source_velocity_sum",
           "vortex_velocity_sum", "vortex_velocity_direct", "vortex_velocity_tree",
           "vortex_self_sum", "vortex_self_velocity", "vortex_self_velocity_twin", "doublet_potential_tree",
           "source_velocity_tree", "FMM_TOL", "vortex_velocity_fmm", "vortex_self_fmm",
           "doublet_potential_fmm", "source_velocity_fmm", "body_velocity_sum",
           "body_velocity_near_sum",
           "body_velocity_tree", "kd_order", "vortex_self_fmm_in_order",
           "vortex_velocity_fmm_in_order", "doublet_potential_fmm_in_order",
           "doublet_potential_gradient_fmm", "doublet_potential_gradient_fmm_in_order",
           "doublet_potential_gradient_sum", "rollup_velocity_fmm_in_order", "rollup_sums",
           "vortex_self_sum_serial", "panels_across_loop", "panels_meeting_loop",
           "panels_near_points", "points_in_box", "mark_unmoved_panels",
           "fence_points", "radial_cut_sum"]
