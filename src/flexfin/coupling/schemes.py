"""Strong fluid-structure coupling within one fluid time step.

The unknown is x = [Theta, dt Theta'], the passive elements' orientations
and (scaled) rates at the step's end.  One evaluation of the coupled map
places the body at x, solves the flow, integrates the structure over the
step with those loads, and returns the structure's answer x_hat; the
residual is r = x_hat - x (the paper's r_i = Theta_hat_i - Theta_tilde_i).
The step has converged when ||r|| <= delta.

Schemes
-------
``aitken``      the paper's algorithm (Sec. 3): x_{i+1} = x_i + omega_i r_i
                with omega_i = omega_0 for the first two updates, then
                omega_i = -omega_{i-1} r_{i-1}.(r_i - r_{i-1}) / |r_i - r_{i-1}|^2.
``fixed_point`` constant relaxation, x_{i+1} = x_i + omega_0 r_i.
``iqn``         IQN-ILS (Degroote et al. 2009): a least-squares model of the
                inverse Jacobian from the differences of residuals and
                structure outputs, reusing those of the previous steps, so a
                step typically converges in two or three evaluations.

The structure's answer x_hat depends on x only through the n generalized
fluid loads, so the answers of a step lie on an n-dimensional (nearly
affine) set, of which the 2n-dimensional x has n directions more.  Relaxed
from a predictor off that set, those directions would shrink only by
(1 - omega) per iteration (slow for the small omega the added mass needs,
and a stall of the scalar Aitken factor with two hinges).  So the relaxed
schemes take the structure's first answer as it is, x_1 = x_hat_0 (when
the first residual is small, see ``_PROJECT_BELOW``), and relax from
there: every later iterate is an affine combination of answers, and the
iteration sees the paper's n unknowns (its omega_0 then applies to the
next iteration, the Aitken update from the one after; a factor <= 0
restarts at omega_0).  IQN-ILS stays on that set by construction
(x_{i+1} = x_hat_i + W alpha).

With the fluid's added mass in the structure (``partitioned``, what the
time loop does for every flexible foil, docs/coupling.md) the coupled
map only sees the error of that added mass, gains ~1e-3 to 1e-1 instead
of ~ -25 to -1e3: every scheme then takes the structure's first answer
as it is, and even the unrelaxed fixed point converges.

All three converge to the same fixed point (the coupled solution); they
differ only in how many evaluations it takes.  A step that does not
converge within ``max_iterations`` raises :class:`ConvergenceError`.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from flexfin.errors import ConvergenceError

SCHEMES = ("aitken", "fixed_point", "iqn")
# The relaxed schemes take the structure's first answer as it is only when
# the first residual is below this [rad]: the answer's own error is below the
# residual (|J| / (1 + |J|) of it for an added-mass gain J), so the body never
# jumps further than this; a start-up step with a poor predictor is relaxed.
_PROJECT_BELOW = 1e-3
# IQN-ILS converges in 2-8 evaluations when it works; after this many it has
# lost its way (e.g. a badly bent body), and Aitken takes the step over.
IQN_PATIENCE = 30
# Partitioned (the added mass in the structure): an IQN update that moves
# the iterate more than this many residuals from the structure's answer
# is refused in favour of one from this step's own secants.
_PARTITIONED_STEP_LIMIT = 10.0


@dataclass
class CouplingResult:
    x: np.ndarray
    payload: object
    iterations: int
    residual: float


@dataclass
class Coupler:
    """Stateful solver of the per-step fixed point (IQN keeps history)."""

    scheme: str = "aitken"
    tolerance: float = 1e-8
    max_iterations: int = 200
    relaxation: float = 1e-2
    reuse_steps: int = 8
    stale_after: int = 8
    fallback_steps: int = 0
    # True where the structure carries the fluid's added mass (the coupled
    # map then contracts by itself): the first update of a step is the
    # structure's answer, x_1 = x_hat_0, in every scheme.
    partitioned: bool = False
    _history: deque = field(default_factory=lambda: deque(maxlen=8))

    def __post_init__(self):
        if self.scheme not in SCHEMES:
            raise ValueError(f"unknown coupling scheme {self.scheme!r}; use one of {SCHEMES}")
        self._history = deque(maxlen=self.reuse_steps)

    def solve(self, evaluate, x0: np.ndarray, *, step: int, time: float) -> CouplingResult:
        """Iterate ``evaluate(x) -> (r, payload)`` from ``x0`` to ||r|| <= tol.

        IQN-ILS that has not converged within ``IQN_PATIENCE`` evaluations
        (or met a non-finite residual) hands the step to the paper's Aitken
        scheme, from ``x0`` again; ``fallback_steps`` counts such steps."""
        if self.scheme != "iqn":
            return self._relaxed(evaluate, x0, step, time, aitken=self.scheme == "aitken")
        try:
            return self._iqn(evaluate, x0, step, time)
        except ConvergenceError as first:
            self._history.clear()
            self.fallback_steps += 1
            try:
                out = self._relaxed(evaluate, x0, step, time, aitken=True)
            except ConvergenceError as second:
                raise ConvergenceError(
                    f"fluid-structure coupling did not converge: IQN-ILS stopped at residual "
                    f"{first.residual:.3e} after {first.iterations} iterations, and the Aitken "
                    f"retry at {second.residual:.3e} after {second.iterations} (tolerance "
                    f"{self.tolerance:g} rad); try more steps per cycle",
                    step=step, time=time, quantity="hinge angles",
                    iterations=first.iterations + second.iterations,
                    residual=second.residual) from None
            return CouplingResult(out.x, out.payload, out.iterations + first.iterations,
                                  out.residual)

    def _iqn_update(self, x, x_hat, r, cols) -> np.ndarray:
        """IQN-ILS's next iterate x_hat + W alpha, alpha = argmin |V alpha + r|,
        from the secant pairs ``cols`` (V, W columns); without any, the
        structure's answer (partitioned) or a relaxed step."""
        if not cols:
            return x_hat if self.partitioned else x + self.relaxation * r
        v = np.column_stack([c for c, _ in cols])
        w = np.column_stack([c for _, c in cols])
        alpha = np.linalg.lstsq(v, -r, rcond=1e-12)[0]
        return x_hat + w @ alpha

    def _fail(self, step, time, iterations, residual):
        raise ConvergenceError(
            f"fluid-structure coupling did not converge in {iterations} iterations "
            f"(residual {residual:.3e} rad > tolerance {self.tolerance:g}); "
            "try coupling = \"iqn\", more steps per cycle, or a smaller relaxation",
            step=step, time=time, quantity="hinge angles", iterations=iterations,
            residual=residual)

    def _relaxed(self, evaluate, x, step, time, aitken: bool) -> CouplingResult:
        omega = self.relaxation
        r_prev = None
        for i in range(1, self.max_iterations + 1):
            r, payload = evaluate(x)
            norm = float(np.linalg.norm(r))
            if not np.isfinite(norm):
                self._fail(step, time, i, norm)
            if norm <= self.tolerance:
                return CouplingResult(x, payload, i, norm)
            if i == 1 and (norm <= _PROJECT_BELOW or self.partitioned):
                # Onto the structure's answers: see the module docstring.
                x = x + r
                continue
            if aitken and r_prev is not None:
                dr = r - r_prev
                omega = -omega * float(r_prev @ dr) / float(dr @ dr)
                if not omega > 0.0:
                    # The added mass makes every useful factor positive; a
                    # factor <= 0 (or NaN) means the scalar secant was fooled
                    # by residuals of different directions: start afresh.
                    omega = self.relaxation
            r_prev = r
            x = x + omega * r
        self._fail(step, time, self.max_iterations, norm)

    def _iqn(self, evaluate, x, step, time) -> CouplingResult:
        limit = min(self.max_iterations, IQN_PATIENCE)
        dim = x.size
        old = [(v[:, j], w[:, j]) for v, w in self._history for j in range(v.shape[1])]
        new: list[tuple[np.ndarray, np.ndarray]] = []
        r_prev = xh_prev = None
        norm_prev = np.inf
        for i in range(1, limit + 1):
            r, payload = evaluate(x)
            norm = float(np.linalg.norm(r))
            if not np.isfinite(norm):
                self._fail(step, time, i, norm)
            x_hat = x + r
            if r_prev is not None:
                new.insert(0, (r - r_prev, x_hat - xh_prev))
            if norm <= self.tolerance:
                if new:
                    self._history.appendleft((np.column_stack([v for v, _ in new]),
                                              np.column_stack([w for _, w in new])))
                return CouplingResult(x, payload, i, norm)
            if i == self.stale_after or (r_prev is not None and norm > norm_prev):
                # The older steps' secants no longer describe this step: they
                # took too long, or their last update made the residual grow.
                old = []
            # The newest secants first, no more than the unknowns: older
            # information only fills the directions this step has not probed.
            x_next = self._iqn_update(x, x_hat, r, (new + old)[:dim])
            if old and self.partitioned and \
                    np.linalg.norm(x_next - x_hat) > _PARTITIONED_STEP_LIMIT * norm:
                # A contracting map needs no update far beyond its residual:
                # the older steps' secants mislead here (measured: NaN at the
                # next evaluation with 8 hinges); this step's own only.
                old = []
                x_next = self._iqn_update(x, x_hat, r, new[:dim])
            r_prev, xh_prev, norm_prev = r, x_hat, norm
            x = x_next
        self._fail(step, time, limit, norm)
