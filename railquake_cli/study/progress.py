"""Progress bookkeeping of a study run (counts, rate, ETA) and the sink the engine reports to.

The engine never prints: it calls a :class:`ProgressSink` (the CLI's implementation draws a rich
progress bar on a terminal, or writes plain lines to stderr and the log file).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Protocol

from railquake_cli.results import (
    CASE_CENSORED,
    CASE_DONE,
    CASE_FAILED,
    CASE_UNSAFE_AT_ZERO,
    STATE_NAMES,
    CaseResult,
)


@dataclass
class Progress:
    """Counts of a run in progress (mutable, owned by the engine's writer loop).

    ``total`` counts every case of the study; ``finished_before`` those already in the file
    when this run started; ``todo`` those this run set out to compute.
    """

    total: int
    finished_before: int
    todo: int
    started: float = field(default_factory=time.monotonic)
    computed: int = 0
    by_state: dict[int, int] = field(default_factory=dict)
    busy_s: float = 0.0

    def add(self, result: CaseResult) -> None:
        self.computed += 1
        self.by_state[result.state] = self.by_state.get(result.state, 0) + 1
        self.busy_s += result.wall_s

    @property
    def finished(self) -> int:
        """Cases finished in the file (before this run and in it)."""
        return self.finished_before + self.computed

    @property
    def failed(self) -> int:
        return self.by_state.get(CASE_FAILED, 0)

    @property
    def elapsed_s(self) -> float:
        return time.monotonic() - self.started

    @property
    def eta_s(self) -> float:
        """Estimated seconds until this run's cases are done (NaN before the first case)."""
        if self.computed == 0:
            return math.nan
        rate = self.computed / max(self.elapsed_s, 1e-9)
        return (self.todo - self.computed) / rate

    def summary(self) -> str:
        parts = [
            f"{self.by_state[s]} {STATE_NAMES[s]}"
            for s in (CASE_DONE, CASE_CENSORED, CASE_UNSAFE_AT_ZERO, CASE_FAILED)
            if self.by_state.get(s)
        ]
        return ", ".join(parts) if parts else "nothing new"


class ProgressSink(Protocol):
    """What the engine reports to (all methods are called from the writer loop)."""

    def start(self, progress: Progress, message: str) -> None: ...

    def case(
        self,
        progress: Progress,
        index: tuple[int, int, int],
        label: str,
        result: CaseResult,
    ) -> None: ...

    def note(self, message: str) -> None: ...

    def finish(self, progress: Progress, message: str) -> None: ...


def format_duration(seconds: float) -> str:
    """``3725`` -> ``1h02m``, ``65`` -> ``1m05s``, NaN -> ``?``."""
    if not math.isfinite(seconds):
        return "?"
    s = int(round(max(seconds, 0.0)))
    if s >= 3600:
        return f"{s // 3600}h{(s % 3600) // 60:02d}m"
    if s >= 60:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s}s"


_UNITS = {"s": 1.0, "m": 60.0, "h": 3600.0, "d": 86400.0}


def parse_duration(text: str) -> float:
    """``"2h"``, ``"90m"``, ``"1h30m"``, ``"45s"``, ``"3600"`` -> seconds.

    Raises
    ------
    ValueError
        Not a duration.
    """
    import re

    raw = text.strip().lower()
    if not raw:
        raise ValueError("empty duration")
    try:
        value = float(raw)
    except ValueError:
        pass
    else:
        if value <= 0 or not math.isfinite(value):
            raise ValueError(f"{text!r}: expected a positive duration")
        return value
    parts = re.findall(r"(\d+(?:\.\d+)?)\s*([smhd])", raw)
    if not parts or re.sub(r"(\d+(?:\.\d+)?)\s*([smhd])", "", raw).strip():
        raise ValueError(f"{text!r}: expected a duration like 2h, 90m, 1h30m or 3600 (seconds)")
    total = sum(float(n) * _UNITS[u] for n, u in parts)
    if total <= 0:
        raise ValueError(f"{text!r}: expected a positive duration")
    return total
