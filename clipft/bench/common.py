"""What the benchmarks share: a progress stand-in that times saved samples, and how figures reach ``--json``."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path


def write_figures(figures: dict | list, path: Path | None) -> None:
    """Write a benchmark's figures to ``path`` (its ``--json``; nothing when None), indented JSON
    ending in a newline, the one format every ``clipft bench`` writes."""
    if path:
        path.write_text(json.dumps(figures, indent=2) + "\n")


@dataclass
class RateProbe:
    """A tqdm stand-in that records when samples were saved (for the steady-state rate)."""

    total: int = 0
    times: list[float] = field(default_factory=list)
    counts: list[int] = field(default_factory=list)

    def __call__(self, **kwargs) -> RateProbe:
        self.total = kwargs.get("total", 0)
        return self

    def update(self, count: int) -> None:
        self.times.append(time.perf_counter())
        self.counts.append(count)

    def set_postfix_str(self, text: str) -> None:
        pass

    def close(self) -> None:
        pass

    def steady_rate(self) -> float:
        """Samples/s from the first saved rollout to the last (excludes process start-up)."""
        if len(self.times) < 2:
            return float("nan")
        return sum(self.counts[1:]) / (self.times[-1] - self.times[0])
