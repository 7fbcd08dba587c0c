"""episodes.jsonl: one record per finished trial, appended as trials end, kept across kills.

A batch's records are appended in one flushed write; a kill keeps all of them or cuts the last line,
which ``repair_records`` drops before a resume. Workers of a parallel run write their own files under
OUTPUT/.workers/, folded into episodes.jsonl (each trial once) when they end or on the next resume.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np

from clipft.eval.protocol import trial_variation
from clipft.tasks import TaskSpec

EPISODES = "episodes.jsonl"
WORKERS = ".workers"


def read_records(path: Path) -> list[dict]:
    """The records of a records file (none when it does not exist)."""
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def done_trials(path: Path) -> dict[tuple[str, str], set[int]]:
    """{(task, scorer): the trials recorded in ``path``}."""
    done: dict[tuple[str, str], set[int]] = {}
    for record in read_records(path):
        done.setdefault((record["task"], record["scorer"]), set()).add(record["trial"])
    return done


def append_records(path: Path, lines: str) -> None:
    """Append a batch's records in one write (a kill keeps all of them or cuts the last line, which
    :func:`repair_records` drops), flushed to disk before the batch counts as done."""
    descriptor = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(descriptor, lines.encode())
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def repair_records(path: Path) -> None:
    """Drop a last line cut short by a killed process, so new records start on a fresh line."""
    if not path.is_file():
        return
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        path.write_bytes(data[: data.rfind(b"\n") + 1])


def absorb_worker_records(output: Path, episodes_path: Path) -> None:
    """Append the workers' finished trials (of this or an interrupted run) to ``episodes_path``."""
    folder = output / WORKERS
    if not folder.exists():
        return
    repair_records(episodes_path)
    done = done_trials(episodes_path)
    lines = []
    for path in sorted(folder.glob("worker-*.jsonl")):
        repair_records(path)
        for line in path.read_text().splitlines():
            if not line.strip():
                continue
            record = json.loads(line)
            finished = done.setdefault((record["task"], record["scorer"]), set())
            if record["trial"] not in finished:
                finished.add(record["trial"])
                lines.append(line)
    if lines:
        append_records(episodes_path, "\n".join(lines) + "\n")
    shutil.rmtree(folder)


def episode_record(
    task: TaskSpec, scorer: str, trial: int, seed: int, steps: int, records, row: int, perturbation: dict | None = None
) -> dict:
    """The record of trial ``trial``, row ``row`` of a lockstep batch's ``run_trials`` answer; ``perturbation``:
    what the trial's perturbation of the images drew (``TrialPerturbation.summary``), kept when there was one."""
    variation = trial_variation(seed, trial, task)
    distance = records.distance[row]
    reached = np.nonzero(distance <= task.success_distance)[0]
    record = {
        "task": task.name,
        "scorer": scorer,
        "trial": trial,
        "variation_seed": variation.seed,
        "variation_index": variation.index,
        "steps": steps,
        "success_any": bool(records.success_any[row]),
        "success_final": None if records.stopped_at_success else bool(records.success_final[row]),
        "metaworld_success_any": bool(records.metaworld_success_any[row]),
        "metaworld_success_final": None if records.stopped_at_success else bool(records.metaworld_success_final[row]),
        "initial_distance": float(distance[0]),
        "final_distance": float(distance[-1]),
        "first_success_step": int(reached[0]) if len(reached) else None,
    }
    # [agreeing, counted] random (probe) and gradient moves per bin of the distance before the move
    for key, agree, count in (
        ("probe_signal", records.probe_agree, records.probe_count),
        ("gradient_signal", records.gradient_agree, records.gradient_count),
    ):
        if count is not None:
            record[key] = [[int(a), int(n)] for a, n in zip(agree[row], count[row], strict=True)]
    if perturbation is not None:
        record["perturbation"] = perturbation
    if trial == 0:
        record["distance"] = [round(float(value), 5) for value in distance]  # the example trial of the plots
    return record
