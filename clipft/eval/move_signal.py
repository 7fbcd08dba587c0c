"""The move signal measure of each CLIP column on held-out controller moves (``EvalConfig.move_datasets``).

Beside text accuracy A (random pairs of thresholded frames), this scores R1 - R2 on the moves the
controller itself makes (``clipft.train.moves.move_signal_metrics``). The "No signal" column is the
reference of a signal that is always 0: silent on moves of the arm alone, and no sign anywhere.
"""

from __future__ import annotations

import numpy as np

from clipft.collect.config import ConfigError
from clipft.scorers import build_scorer
from clipft.train.moves import DISTANCE_LABELS, SIZE_LABELS, find_moves, load_moves, move_margins, move_signal_metrics


def move_signal_table(cfg, tasks, loaded: dict) -> dict:
    """{task: {column: metrics}} for the CLIP and no-signal columns, on ``cfg.move_datasets``."""
    table: dict = {}
    recorded = move_dataset_tasks(cfg.move_datasets)
    frames_cache: dict = {}  # (task, input size, crop) -> (frames, moves)
    for task in tasks:
        for scorer_config in cfg.scorers:
            if scorer_config.kind not in ("clip", "none"):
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
                margin = move_margins(scorer.encode_pixels, frames, moves, scorer.text_features)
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


def _value(value, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def move_signal_markdown(table: dict, section) -> list[str]:
    """The sections of table.md for ``move_signal_table``'s answer (``section(title, header, rows)``)."""
    rows, by_size, by_distance = [], [], []
    for task, columns in table.items():
        for scorer, metrics in columns.items():
            rows.append(
                [
                    task,
                    scorer,
                    f"{_value(metrics['agreement'])} ({metrics['agreement_moves']})",
                    f"{_value(metrics['still_abs_median'], 3)} / {_value(metrics['still_abs_p90'], 3)} "
                    f"({metrics['still_moves']})",
                    f"{_value(metrics['moving_abs_median'], 3)} ({metrics['moving_moves']})",
                    _value(metrics["still_to_moving"]),
                    _value(metrics["progress_correlation"]),
                ]
            )
            for target, key in ((by_size, "agreement_by_size"), (by_distance, "agreement_by_distance")):
                cells = [f"{_value(value)} ({count})" for value, count in metrics[key].values()]
                target.append([task, scorer, *cells])
    return [
        section(
            "Signal on held-out controller moves: sign agreement on moves that changed the distance, "
            "abs(R1 - R2) on moves of the arm alone (median / p90) and on moves of the object (median), "
            "their ratio, and the per-trial correlation of the accumulated signal with -distance",
            ["Task", "Scorer", "agreement", "arm alone", "object moved", "ratio", "correlation"],
            rows,
        ),
        section("Move sign agreement by the move's change of distance", ["Task", "Scorer", *SIZE_LABELS], by_size),
        section(
            "Move sign agreement by the distance to the goal before the move",
            ["Task", "Scorer", *DISTANCE_LABELS],
            by_distance,
        ),
    ]
