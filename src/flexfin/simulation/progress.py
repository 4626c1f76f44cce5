"""The progress bar of one run (`flexfin run`, `flexfin.simulate`): steps
done against those expected, on stderr. A sweep's bar of cases is
:mod:`flexfin.sweep.progress`."""

from __future__ import annotations


def step_bar(expected: int, cycle: int, ceiling: int, show: bool):
    """A bar of steps on stderr (tqdm) when ``show``, else one that draws nothing."""
    return StepBar(expected, cycle, ceiling) if show else NoBar()


class StepBar:
    """Steps done of those expected: ``expected`` (min_cycles cycles) at
    first, one ``cycle`` more each time the run goes on past it, never more
    than ``ceiling`` (max_cycles cycles). A run that becomes periodic early
    fills its bar; one with the max_cycles x steps total never would."""

    def __init__(self, expected: int, cycle: int, ceiling: int):
        from tqdm import tqdm

        self.cycle, self.ceiling = cycle, ceiling
        self.bar = tqdm(total=expected, unit="step", desc="flexfin", leave=False)

    def advance(self) -> None:
        """One step more; grow the total first when the run went past it."""
        if self.bar.n >= self.bar.total:
            self.bar.total = min(self.bar.total + self.cycle, self.ceiling)
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()


class NoBar:
    def advance(self) -> None:
        pass

    def close(self) -> None:
        pass
