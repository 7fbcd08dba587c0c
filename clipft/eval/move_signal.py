"""The move signal measure of each CLIP column on held-out controller moves (``EvalConfig.move_datasets``).

Beside text accuracy A (random pairs of thresholded frames), this scores R1 - R2 on the moves the
controller itself makes (``clipft.train.moves.move_signal_metrics``); ``report`` writes its tables.
The "No signal" column is the reference of a signal that is always 0: silent on moves of the arm
alone, and no sign anywhere.
"""

from __future__ import annotations

import numpy as np

from clipft.errors import ConfigError
from clipft.scorers import build_scorer
from clipft.train.moves import find_moves, load_moves, move_margins, move_signal_metrics


def move_signal_table(cfg, tasks, loaded: dict) -> dict:
    """{task: {column: metrics}} for the CLIP and no-signal columns, on ``cfg.move_datasets``."""
    table: dict = {}
    recorded = move_dataset_tasks(cfg.move_datasets)
    frames_cache: dict = {}  # (task, input size, crop) -> (frames, moves)
    margins_cache: dict = {}  # (task, model) -> R1 - R2: the columns of one model (follow, random sign) share it
    for task in tasks:
        for scorer_config in cfg.scorers:
            skipped = scorer_config.kind not in ("clip", "none") or cfg.perturbs_images(scorer_config)
            if skipped or not scorer_config.runs_on(task.name):
                continue
            scorer = build_scorer(scorer_config, task, loaded) if scorer_config.kind == "clip" else None
            size, crop = (scorer.image_size, scorer.crop) if scorer is not None else (32, None)
            key = (task.name, size, tuple(crop or ()))
            if task.name not in recorded:
                continue
            if key not in frames_cache:
                (frames,) = load_moves(cfg.move_datasets, size, [task.name], crop=crop)
                frames_cache[key] = (frames, find_moves(frames))
            frames, moves = frames_cache[key]
            if scorer is None:
                margin = np.zeros(len(moves))
            else:
                model_key = (task.name, repr(scorer_config.model))
                if model_key not in margins_cache:
                    margins_cache[model_key] = move_margins(scorer.encode_pixels, frames, moves, scorer.text_features)
                margin = margins_cache[model_key]
            table.setdefault(task.name, {})[scorer_config.name] = move_signal_metrics(margin, moves)
    return table


def move_dataset_tasks(sources: list[str]) -> set[str]:
    """The tasks of the given move datasets; a dataset that is not one is a ConfigError."""
    from clipft.collect.dataset import CLIPFT_META, DatasetMeta
    from clipft.eval.moves import MOVES_SOURCE
    from clipft.train.data import resolve_dataset_root

    tasks = set()
    for source in sources:
        root = resolve_dataset_root(source)
        if not (root / CLIPFT_META).is_file():
            raise ConfigError(f"move dataset {source}: {CLIPFT_META} is missing; record it with `clipft collect-moves`")
        meta = DatasetMeta.read(root)
        if meta.source != MOVES_SOURCE:
            raise ConfigError(
                f"move dataset {source}: it holds {meta.source} samples, not controller moves; "
                "record move datasets with `clipft collect-moves`"
            )
        tasks.add(meta.task)
    return tasks
