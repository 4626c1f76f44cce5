"""The optimization's progress bar (tqdm, on stderr): designs evaluated of
the budget, the best objective so far and the time left.

The time left is at most sum over models of (seconds per evaluation of the
model so far) x (its evaluations left in the budget): an upper bound,
since a converged DE run stops before its share is spent. A model not yet
timed (the time-domain confirmations, before the first) is named with its
count instead of a guess.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Any

from flexfin.optimize.budget import Budget
from flexfin.sweep.progress import clock

__all__ = ["SearchProgress"]


class SearchProgress:
    """One bar for the whole optimization; ``show`` None: only on a terminal."""

    def __init__(self, budget: Budget, show: bool | None, desc: str):
        if show is None:
            show = bool(getattr(sys.stderr, "isatty", lambda: False)())
        self.budget = budget
        self.seconds = {model: 0.0 for model in budget.plan.limits}
        self.timed = {model: 0 for model in budget.plan.limits}
        self.best = ""
        self._live = 0        # bar steps already made by time-domain cases of this batch
        self.bar = None
        if show:
            from tqdm import tqdm

            self.bar = tqdm(total=budget.plan.budget, desc=desc, unit="design", file=sys.stderr,
                            dynamic_ncols=True, leave=True,
                            bar_format="{desc}: {n_fmt}/{total_fmt} designs |{bar}| "
                                       "[{elapsed}{postfix}]")
            self._postfix()

    def time_left(self) -> str:
        """'<= mm:ss', with '+ N time-domain runs' for an untimed model."""
        known, untimed = 0.0, []
        for model in self.budget.plan.limits:
            left = self.budget.remaining(model)
            if not left:
                continue
            if self.timed[model]:
                known += self.seconds[model] / self.timed[model] * left
            else:
                untimed.append(f"{left} {'time-domain runs' if model == 'nonlinear' else 'linear'}")
        text = f"<= {clock(known)}"
        return text + "".join(f" + {u}" for u in untimed)

    def _postfix(self) -> None:
        if self.bar is None:
            return
        parts = [self.best] if self.best else []
        parts.append(f"left {self.time_left()}")
        self.bar.set_postfix_str(", ".join(parts), refresh=True)

    def evaluated(self, model: str, count: int, seconds: float, ran: int) -> None:
        """A batch of ``count`` designs of ``model`` is done (``ran`` of them
        run, the rest from the journal) in ``seconds``."""
        if ran:
            self.seconds[model] += seconds
            self.timed[model] += ran
        if self.bar is not None:
            self.bar.update(max(0, count - self._live))
        self._live = 0
        self._postfix()

    def set_best(self, text: str) -> None:
        """The best objective so far, as 'best eta_actuator 0.281 (linear)'."""
        self.best = text
        self._postfix()

    def case_bar(self) -> _CaseTicks:
        """What run_tasks reports to while a batch of time-domain cases runs:
        each finished case moves the bar by one design."""
        return _CaseTicks(self)

    def close(self) -> None:
        if self.bar is not None:
            self._postfix()
            self.bar.close()


class _CaseTicks:
    """The sweep progress interface (tick, finished, close) on the optimization's bar."""

    def __init__(self, owner: SearchProgress):
        self.owner = owner

    def tick(self, running: int) -> None:
        pass

    def finished(self, outcome: Mapping[str, Any]) -> None:
        owner = self.owner
        if owner.bar is not None:
            owner.bar.update(1)
            owner._live += 1

    def close(self) -> None:
        pass
