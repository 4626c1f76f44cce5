"""The sweep's progress bar: cases finished of those to run, with running,
failed, skipped and an ETA (tqdm, on stderr)."""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping
from typing import Any

__all__ = ["Progress"]


def clock(seconds: float) -> str:
    """``seconds`` as mm:ss, or h:mm:ss from an hour."""
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class Progress:
    """One tqdm bar: cases finished of those to run; running, failed, ETA."""

    def __init__(self, total: int, skipped: int, show: bool | None, desc: str):
        if show is None:
            show = bool(getattr(sys.stderr, "isatty", lambda: False)())
        self.total = total
        self.skipped = skipped
        self.done = 0
        self.failed = 0
        self.running = 0
        self.start = time.monotonic()
        self.bar = None
        if show and total:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=desc, unit="case", file=sys.stderr,
                            dynamic_ncols=True, leave=True,
                            bar_format="{desc}: {n_fmt}/{total_fmt} |{bar}| [{elapsed}{postfix}]")
            self._postfix()

    def _postfix(self) -> None:
        if self.bar is None:
            return
        finished = self.done + self.failed
        if finished:
            rate = (time.monotonic() - self.start) / finished
            eta = clock(rate * (self.total - finished))
        else:
            eta = "?"
        parts = [f"running={self.running}", f"failed={self.failed}"]
        if self.skipped:
            parts.append(f"skipped={self.skipped}")
        parts.append(f"eta={eta}")
        self.bar.set_postfix_str(", ".join(parts), refresh=True)

    def tick(self, running: int) -> None:
        self.running = running
        self._postfix()

    def finished(self, outcome: Mapping[str, Any]) -> None:
        if outcome.get("status") == "done":
            self.done += 1
        else:
            self.failed += 1
        if self.bar is not None:
            self.bar.update(1)
            self._postfix()

    def close(self) -> None:
        if self.bar is not None:
            self.running = 0
            self._postfix()
            self.bar.close()
