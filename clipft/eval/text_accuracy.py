"""Paper Table 5: text accuracy A of each CLIP column on held-out frames, and A by |y2 - y1|."""

from __future__ import annotations

import numpy as np

from clipft.errors import ConfigError
from clipft.eval.config import EvalConfig
from clipft.scorers import build_scorer
from clipft.tasks import TaskSpec

GAP_EDGES = (0.0, 0.005, 0.01, 0.02, 0.05, float("inf"))
"""Bins of |y2 - y1| (m) for text accuracy by gap: near-ties are where a model errs."""
GAP_LABELS = ("< 0.5 cm", "0.5-1 cm", "1-2 cm", "2-5 cm", ">= 5 cm")


def check_text_accuracy_datasets(sources: list[str]) -> None:
    """Every held-out dataset must exist and carry its task's texts (checked before any trial)."""
    from clipft.collect.dataset import CLIPFT_META
    from clipft.train.data import resolve_dataset_root

    for source in sources:
        if not (resolve_dataset_root(source) / CLIPFT_META).is_file():
            raise ConfigError(
                f"held-out dataset {source}: no task texts ({CLIPFT_META} is missing); collect it with `clipft collect`"
            )


def accuracy_by_gap(correct, gap) -> dict[str, list]:
    """{bin label: [accuracy or None, pairs]} of per-pair correctness (bool) binned by |y2 - y1| (m)."""
    from clipft.scoring import binned_share

    return binned_share(correct, np.ones(len(correct), dtype=bool), gap, GAP_EDGES, GAP_LABELS)


def text_accuracy_table(cfg: EvalConfig, tasks: list[TaskSpec], loaded: dict) -> tuple[dict, dict]:
    """Paper Table 5: A over random pairs of held-out frames, per task and CLIP scorer; and, beside
    it, A by |y2 - y1| (``accuracy_by_gap``)."""
    import torch

    from clipft.scoring import margin_correct, similarity_difference
    from clipft.train.data import load_task_frames, sample_pairs

    table: dict = {}
    by_gap: dict = {}
    held_out: dict = {}  # (task, input size, crop) -> its frames, loaded once for every column and member
    scored: dict = {}  # (task, model) -> R1 - R2 of the pairs: a model in several columns is encoded once
    for scorer_config in cfg.scorers:
        if scorer_config.kind != "clip" or cfg.perturbs_images(scorer_config):
            continue  # the held-out sets are clean renders: a perturbed column's A would be its clean A
        for task in tasks:
            if not scorer_config.runs_on(task.name):
                continue
            margins = []  # R1 - R2 of each pair of the column's model
            members = [build_scorer(scorer_config, task, loaded)]
            for model, member in zip(scorer_config.models(), members, strict=True):
                key = (task.name, member.image_size, tuple(member.crop or ()))
                try:
                    if key not in held_out:
                        (held_out[key],) = load_task_frames(
                            cfg.text_accuracy_datasets, member.image_size, [task.name], crop=member.crop
                        )
                except ConfigError:
                    break  # no held-out data for this task
                frames = held_out[key]
                if not margins:  # the same pairs for every column and member: the frames come in the datasets' order
                    generator = torch.Generator().manual_seed(cfg.seed)
                    _, first, second = sample_pairs([frames], cfg.text_accuracy_pairs, generator)
                    used = torch.unique(torch.cat([first, second]))
                    y1, y2 = frames.y[first], frames.y[second]
                if (task.name, repr(model)) not in scored:
                    features = torch.zeros(len(frames), member.text_features.shape[1])
                    pixels = frames.images[used]
                    features[used] = torch.cat(
                        [member.encode_pixels(pixels[start : start + 256]) for start in range(0, len(pixels), 256)]
                    )
                    margin = similarity_difference(features[first], features[second], member.text_features)
                    scored[(task.name, repr(model))] = margin
                margins.append(scored[(task.name, repr(model))])
            if not margins:
                continue
            correct = margin_correct(torch.stack(margins).mean(0), y1, y2)
            table.setdefault(task.name, {})[scorer_config.name] = float(correct.double().mean())
            by_gap.setdefault(task.name, {})[scorer_config.name] = accuracy_by_gap(correct, (y1 - y2).abs())
    return table, by_gap
