"""The figures of an evaluation: distance curves of trial 0, success bars, and trial GIFs."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from clipft.eval.records import read_records
from clipft.tasks import TaskSpec


def gif_path(output: Path, task: str, scorer: str) -> Path:
    return output / f"gif_{task}_{re.sub(r'[^A-Za-z0-9._-]+', '_', scorer)}.gif"


def save_gif(path: Path, frames: list[np.ndarray], frame_ms: int = 100) -> None:
    from PIL import Image

    images = [Image.fromarray(frame) for frame in frames]
    partial = path.with_name(path.name + ".partial")
    images[0].save(partial, format="GIF", save_all=True, append_images=images[1:], duration=frame_ms, loop=0)
    partial.replace(path)


def plot_results(output: Path, tasks: list[TaskSpec], results: dict, episodes_path: Path) -> None:
    """distance_<task>.png (trial 0 of every column) and success.png (any-step success by column)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    records = read_records(episodes_path)
    for task in tasks:
        examples = [row for row in records if row["task"] == task.name and "distance" in row]
        if not examples:
            continue
        figure, axis = plt.subplots(figsize=(6, 3.5), dpi=100)
        for row in examples:
            axis.plot(row["distance"], label=row["scorer"])
        axis.axhline(task.success_distance, color="grey", linestyle="--", label="success tolerance")
        axis.set_xlabel("control step")
        axis.set_ylabel("handle distance to goal (m)")
        axis.set_title(f"{task.name}: trial 0")
        axis.legend()
        figure.tight_layout()
        figure.savefig(output / f"distance_{task.name}.png")
        plt.close(figure)
    success, scorers = results["success"], results["scorers"]
    names = [task.name for task in tasks if task.name in success]
    if names:
        figure, axis = plt.subplots(figsize=(max(6, 1.4 * len(names)), 3.5), dpi=100)
        width = 0.8 / max(1, len(scorers))
        for number, scorer in enumerate(scorers):
            values = [success[name].get(scorer, {}).get("success_any", np.nan) for name in names]  # no bar: no trials
            axis.bar(np.arange(len(names)) + number * width, values, width, label=scorer)
        axis.set_xticks(np.arange(len(names)) + width * (len(scorers) - 1) / 2, names, rotation=20)
        axis.set_ylim(0, 1.05)
        axis.set_ylabel("success rate (any step)")
        axis.legend()
        figure.tight_layout()
        figure.savefig(output / "success.png")
        plt.close(figure)
