"""The figures of the success tables, from the records: rates, Wilson intervals, first-success steps,
per-protocol-set rates and the closed-loop signal agreement of each (task, column)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clipft.control.closed_loop import PROBE_DISTANCE_LABELS
from clipft.eval.config import EvalConfig
from clipft.eval.protocol import protocol_set_size, protocol_trial
from clipft.eval.records import read_records
from clipft.tasks import TaskSpec


def summarise(cfg: EvalConfig, tasks: list[TaskSpec], episodes_path: Path) -> dict:
    """results.json's success figures: {"success": {task: {column: entry}}, "scorers", "tasks"}."""
    records = read_records(episodes_path)
    success: dict = {}
    for task in tasks:
        for scorer in cfg.scorers:
            rows = [row for row in records if row["task"] == task.name and row["scorer"] == scorer.name]
            if not rows:
                continue
            entry = {
                key: mean_measured([row[key] for row in rows])
                for key in ("success_any", "success_final", "metaworld_success_any", "metaworld_success_final")
            } | {"trials": len(rows)}
            entry["success_any_ci95"] = list(wilson_interval(sum(row["success_any"] for row in rows), len(rows)))
            first = [row["first_success_step"] for row in rows if row["first_success_step"] is not None]
            entry["first_success_median"] = float(np.median(first)) if first else None
            early = sum(
                row["first_success_step"] is not None and row["first_success_step"] <= row["steps"] / 4 for row in rows
            )
            entry["success_first_quarter"] = early / len(rows)
            entry["success_first_quarter_ci95"] = list(wilson_interval(early, len(rows)))
            size = protocol_set_size(task)
            if size and max(row["trial"] for row in rows) >= size:  # more than one protocol set
                sets: dict[int, list[bool]] = {}  # by the seed whose protocol the set repeats
                for row in rows:
                    sets.setdefault(protocol_trial(cfg.seed, row["trial"], task)[0], []).append(row["success_any"])
                entry["success_any_by_set"] = {
                    str(seed): float(np.mean(values)) for seed, values in sorted(sets.items())
                }
            for kind in ("probe", "gradient"):
                moves = [row[f"{kind}_signal"] for row in rows if f"{kind}_signal" in row]
                by_bin = np.sum(moves, axis=0) if moves else np.zeros((len(PROBE_DISTANCE_LABELS), 2), dtype=int)
                agree, counted = by_bin.sum(axis=0)
                if counted:  # a scorer with a signal, on moves that changed the distance
                    entry[f"{kind}_signal_agreement"] = float(agree / counted)
                    entry[f"{kind}_moves"] = int(counted)
                    entry[f"{kind}_signal_by_distance"] = {
                        label: [float(a / n) if n else None, int(n)]
                        for label, (a, n) in zip(PROBE_DISTANCE_LABELS, by_bin, strict=True)
                    }
            success.setdefault(task.name, {})[scorer.name] = entry
    return {
        "success": success,
        "scorers": [scorer.name for scorer in cfg.scorers],
        "tasks": [task.name for task in tasks],
    }


def mean_measured(values: list) -> float | None:
    """The mean of the measured values (None: not measured, e.g. the last step of a trial stopped at success)."""
    measured = [value for value in values if value is not None]
    return float(np.mean(measured)) if measured else None


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """The 95% Wilson score interval of a success rate (sound at 0/n and n/n, unlike the normal one)."""
    if trials <= 0:
        raise ValueError("wilson_interval: trials must be >= 1")
    rate = successes / trials
    centre = (rate + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * np.sqrt(rate * (1 - rate) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return float(max(0.0, centre - half)), float(min(1.0, centre + half))
