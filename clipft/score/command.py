"""``clipft score``: score every episode of a source with a clipft model and write the results.

DIR/scores.csv has one row per frame (episode_index, frame_index, signal, progress, y),
DIR/summary.json the model, the texts and the figures (overall and per episode), and
DIR/progress_<episode>.png progress and y against the frame for the first episodes. Everything
is computed first and written into a temporary folder beside DIR that is renamed to DIR at
the end, so a failed run leaves nothing behind.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clipft.errors import ConfigError
from clipft.score.config import ScoreConfig
from clipft.score.sources import Episode, SourceError, open_source

SCORES = "scores.csv"
SUMMARY = "summary.json"
FLIP_AGREEMENT = (
    "share of scored frames whose single-text reward cos(h[t] - h[t-1], g) changes sign when the instruction "
    "T1 is swapped for T2 (R1 and R2 of opposite signs); R1 - R2 itself negates exactly under the swap"
)


@dataclass
class ScoreResult:
    output: Path
    summary: dict


def resolve_texts(cfg: ScoreConfig, source) -> tuple[str, str, str]:
    """(T1, T2, where they came from): --t1/--t2, else --task, else the dataset's meta/clipft.json."""
    if cfg.t1.strip():
        return cfg.t1.strip(), cfg.t2.strip(), "--t1/--t2"
    if cfg.task:
        from clipft.tasks import TASKS

        return TASKS[cfg.task].t1, TASKS[cfg.task].t2, f"task {cfg.task}"
    texts = source.texts()
    if texts is None:
        from clipft.tasks import TASKS

        raise ConfigError(
            f"{source.description} carries no task texts (only clipft datasets do, in meta/clipft.json); "
            f"give them with --task NAME ({', '.join(TASKS)}) or --t1 'INSTRUCTION' --t2 'OPPOSITE'"
        )
    return texts[0], texts[1], "meta/clipft.json"


def spearman(values: np.ndarray, reference: np.ndarray) -> float:
    """Spearman's rank correlation, NaN where it is undefined (fewer than 3 values or a constant one)."""
    from scipy.stats import spearmanr

    if len(values) < 3 or np.ptp(values) == 0 or np.ptp(reference) == 0:
        return float("nan")
    return float(spearmanr(values, reference).statistic)


def episode_figures(episode: Episode, scores) -> dict:
    """Per-episode figures: correlation of progress with y (or frame order), flip and sign agreement."""
    reference = episode.y if episode.y is not None else np.arange(len(episode.frames), dtype=np.float64)
    similarities = scores.similarities[1:]
    flips = np.sign(similarities[:, 0]) * np.sign(similarities[:, 1]) < 0
    figures = {
        "episode_index": int(episode.index),
        "frames": int(len(episode.frames)),
        "value_order_correlation": spearman(scores.progress, reference),
        "flip_agreement": float(flips.mean()) if len(flips) else float("nan"),
        "final_progress": float(scores.progress[-1]),
    }
    if episode.y is not None:
        change = np.diff(episode.y)
        moving = change != 0
        agree = np.sign(scores.signal[1:][moving]) == np.sign(change[moving])
        figures["sign_agreement"] = float(agree.mean()) if moving.any() else float("nan")
    return figures


def _mean(values: list[float]) -> float | None:
    finite = [value for value in values if np.isfinite(value)]
    return float(np.mean(finite)) if finite else None


def _plot(path: Path, episode: Episode, progress: np.ndarray, t1: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(7, 3.5))
    axis.plot(episode.frame_indices, progress, color="tab:blue", label="progress (sum of R1 - R2)")
    axis.set_xlabel("frame")
    axis.set_ylabel("progress", color="tab:blue")
    if episode.y is not None:
        other = axis.twinx()
        other.plot(episode.frame_indices, episode.y, color="tab:orange", label="y = -distance")
        other.set_ylabel("y = -distance (m)", color="tab:orange")
    axis.set_title(f"episode {episode.index}: {t1}", fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def _prepare_output(output: Path) -> None:
    if output.exists() and (not output.is_dir() or any(output.iterdir())):
        raise ConfigError(f"output {output} already exists and is not an empty folder; choose a new --output")


def score(cfg: ScoreConfig, progress_factory=None) -> ScoreResult:
    """Score ``cfg.source`` with ``cfg.model`` against T1/T2; see the module docstring."""
    import pandas as pd
    import torch
    from tqdm import tqdm

    from clipft.models import image_crop_of
    from clipft.score.api import ProgressModel

    cfg.validate()
    output = Path(cfg.output)
    _prepare_output(output)
    torch.set_num_threads(cfg.threads)
    source = open_source(cfg.source, cfg.image_key)
    t1, t2, texts_from = resolve_texts(cfg, source)
    model = ProgressModel(cfg.model, t1, t2, device=cfg.device, batch_size=cfg.batch_size)

    rows, per_episode, plotted = [], [], []
    frames, seconds = 0, 0.0
    bar = (progress_factory or tqdm)(desc="score", unit="episode")
    start = time.perf_counter()
    for episode in source.episodes(cfg.episodes):
        scored_at = time.perf_counter()
        scores = model.score_episode(episode.frames)
        seconds += time.perf_counter() - scored_at
        frames += len(episode.frames)
        per_episode.append(episode_figures(episode, scores))
        y = episode.y if episode.y is not None else np.full(len(episode.frames), np.nan)
        rows.append(
            pd.DataFrame(
                {
                    "episode_index": episode.index,
                    "frame_index": episode.frame_indices,
                    "signal": scores.signal,
                    "progress": scores.progress,
                    "y": y,
                }
            )
        )
        if len(plotted) < cfg.plots:
            plotted.append(
                (Episode(episode.index, episode.frames[:0], episode.frame_indices, episode.y), scores.progress)
            )
        bar.update(1)
    bar.close()
    if not rows:
        raise SourceError(f"{source.description}: no episodes to score")
    total = time.perf_counter() - start
    has_y = any(episode.get("sign_agreement") is not None for episode in per_episode)
    summary = {
        "source": cfg.source,
        "source_kind": source.kind,
        "image_key": getattr(source, "image_key", None),
        "model": {
            "architecture": cfg.model.architecture,
            "pretrained": cfg.model.pretrained,
            "image_crop": image_crop_of(cfg.model),
            "input_size": model.scorer.image_size,
        },
        "t1": t1,
        "t2": t2,
        "texts_from": texts_from,
        "episodes": len(per_episode),
        "frames": frames,
        "correlated_with": "y" if has_y else "frame order",
        "value_order_correlation": _mean([episode["value_order_correlation"] for episode in per_episode]),
        "episodes_correlated": int(sum(np.isfinite(episode["value_order_correlation"]) for episode in per_episode)),
        "flip_agreement": _mean([episode["flip_agreement"] for episode in per_episode]),
        "flip_agreement_definition": FLIP_AGREEMENT,
        "sign_agreement": _mean([episode.get("sign_agreement", float("nan")) for episode in per_episode]),
        "model_frames_per_s": frames / seconds if seconds else None,
        "frames_per_s": frames / total if total else None,
        "per_episode": [
            {
                key: (None if isinstance(value, float) and not np.isfinite(value) else value)
                for key, value in episode.items()
            }
            for episode in per_episode
        ],
    }

    output.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{output.name}.", dir=output.parent))
    try:
        pd.concat(rows, ignore_index=True).to_csv(staging / SCORES, index=False)
        (staging / SUMMARY).write_text(json.dumps(summary, indent=2) + "\n")
        for episode, progress in plotted:
            _plot(staging / f"progress_{episode.index}.png", episode, progress, t1)
        if output.exists():
            output.rmdir()  # empty (checked above)
        os.replace(staging, output)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return ScoreResult(output=output, summary=summary)
