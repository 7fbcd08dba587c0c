"""Validation during training: held-out text accuracy A and the move signal measures.

Both run on the unwrapped model in eval mode and restore its training mode; the validation pairs
are drawn once per run from its seed, so every evaluation of a run scores the same pairs.
"""

from __future__ import annotations

import torch

from clipft.preprocess import encode_frames
from clipft.scoring import text_accuracy
from clipft.train.batches import PromptTable, derived_seed
from clipft.train.data import TaskFrames, sample_pairs
from clipft.train.moves import move_margins, move_signal_metrics


def validation_pairs(tasks: list[TaskFrames], count: int, seed: int) -> dict[str, tuple[torch.Tensor, torch.Tensor]]:
    """Fixed random validation pairs per task (the same at every evaluation of a run)."""
    generator = torch.Generator().manual_seed(derived_seed(seed, "validation"))
    pairs = {}
    for task in tasks:
        _, first, second = sample_pairs([task], count, generator)
        pairs[task.name] = (first, second)
    return pairs


@torch.no_grad()
def evaluate_text_accuracy(
    model, tasks: list[TaskFrames], pairs: dict, prompts: PromptTable, mean, std, device
) -> dict[str, float]:
    """Held-out text accuracy A per task (paper eq. for A) on fixed validation pairs."""
    was_training = model.training
    model.eval()
    text_features = model.encode_text(prompts.tokens.to(device)).float().cpu()
    accuracy = {}
    for number, task in enumerate(tasks):
        first, second = pairs[task.name]
        used = torch.unique(torch.cat([first, second]))
        features = torch.zeros(len(task), text_features.shape[1])
        features[used] = encode_frames(model, task.images[used], mean, std, device)
        accuracy[task.name] = text_accuracy(
            features[first], features[second], text_features[prompts.rows[number]], task.y[first], task.y[second]
        )
    model.train(was_training)
    return accuracy


MOVE_METRICS_LOGGED = ("agreement", "still_abs_median", "still_to_moving", "progress_correlation")
"""The move signal measures logged at every evaluation (``move_signal_metrics``), as moves/<task>/<name>."""


@torch.no_grad()
def evaluate_moves(model, held_out: list, mean, std, device) -> dict[str, dict]:
    """The move signal measure per task (``move_signal_metrics``) on held-out (frames, moves, tokens)."""
    was_training = model.training
    model.eval()
    metrics = {}
    for frames, moves, tokens in held_out:
        text_features = model.encode_text(tokens.to(device)).float().cpu()
        margin = move_margins(
            lambda images: encode_frames(model, images, mean, std, device), frames, moves, text_features
        )
        metrics[frames.name] = move_signal_metrics(margin, moves)
    model.train(was_training)
    return metrics


def flat_move_metrics(metrics: dict[str, dict]) -> dict[str, float]:
    """The logged measures as one metrics row: {moves/<task>/<name>: value}."""
    return {
        f"moves/{task}/{name}": values[name]
        for task, values in metrics.items()
        for name in MOVE_METRICS_LOGGED
        if values.get(name) is not None
    }
