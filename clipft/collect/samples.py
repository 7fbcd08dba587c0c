"""Reading a dataset's non-image columns straight from its parquet files, and its coverage of y."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


def load_samples(root: Path, columns: list[str]) -> dict[str, np.ndarray]:
    """Read non-image columns of a dataset straight from its parquet files (fast, no decoding)."""
    import pyarrow.parquet as parquet

    files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
    if not files:
        return {column: np.zeros((0,)) for column in columns}
    tables = [parquet.read_table(file, columns=columns) for file in files]
    result = {}
    for column in columns:
        values = [np.asarray(table.column(column).to_pylist()) for table in tables]
        result[column] = np.concatenate(values) if values else np.zeros((0,))
    return result


@dataclass(frozen=True)
class Coverage:
    """How the samples of a dataset cover the handle's range, in each direction."""

    samples: int
    towards: int
    """Samples whose y increased (the handle moved towards its goal)."""
    y_min: float
    y_max: float
    bin_edges: list[float]
    towards_per_bin: list[int]
    away_per_bin: list[int]

    @property
    def away(self) -> int:
        return self.samples - self.towards

    @property
    def bins_with_both_directions(self) -> int:
        return sum(1 for t, a in zip(self.towards_per_bin, self.away_per_bin, strict=True) if t and a)


def coverage(root: Path, bins: int = 10) -> Coverage:
    """Direction counts over ``bins`` equal-width bins of y (the card's table and ``clipft info``)."""
    return coverage_of(load_samples(root, ["y", "y_previous"]), bins)


def coverage_of(samples: dict[str, np.ndarray], bins: int = 10) -> Coverage:
    """``coverage`` of already loaded ``y`` and ``y_previous`` columns."""
    y = samples["y"].reshape(-1)
    towards = (y - samples["y_previous"].reshape(-1)) > 0
    if not len(y):
        return Coverage(0, 0, float("nan"), float("nan"), [], [], [])
    edges = np.linspace(y.min(), max(y.max(), y.min() + 1e-6), bins + 1)
    towards_counts, _ = np.histogram(y[towards], bins=edges)
    away_counts, _ = np.histogram(y[~towards], bins=edges)
    return Coverage(
        samples=len(y),
        towards=int(towards.sum()),
        y_min=float(y.min()),
        y_max=float(y.max()),
        bin_edges=[float(edge) for edge in edges],
        towards_per_bin=[int(count) for count in towards_counts],
        away_per_bin=[int(count) for count in away_counts],
    )
