"""Controller moves and the signal measured as the controller uses it.

A move is two consecutive control steps of one trial of a move dataset (``clipft collect-moves``):
the images before and after, the robot's and the object's displacement and the true change of the
distance to the goal. Text accuracy A scores random pairs of thresholded frames; the controller
instead reads R1 - R2 of its own small moves, most of which leave the object still, and divides it
by a move of a few millimetres (paper eq. grad). ``move_signal_metrics`` scores a model on such
moves; ``still_moves`` and ``moving_moves`` give the training pairs that target them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from clipft.scoring import binned_share, similarity_difference
from clipft.train.data import TaskFrames, load_task_frames

MOVE_COLUMNS = ("robot_position", "object_position", "success_distance", "rollout_step")
"""Columns of a move dataset kept beside the images."""

STILL_OBJECT = 5e-4
"""A move leaves the object still when the object moved less than this (m): a camera cannot show
a smaller change..."""
ARM_MOVED = 1e-3
"""...while the robot moved more than this (m): the arm moving alone."""
CHANGED_DISTANCE = STILL_OBJECT
"""A move counts in the sign agreement when it changed the distance to the goal by more than this (m)."""
MOVING_OBJECT = 1e-3
"""A move moved the object (for the signal's size on moving moves) when the distance changed by more than this (m)."""
SIZE_EDGES = (0.0, 0.002, 0.005, 0.01, float("inf"))
SIZE_LABELS = ("< 2 mm", "2-5 mm", "5-10 mm", ">= 10 mm")
"""Bins of the move's true change of distance |d[t-1] - d[t]|."""
DISTANCE_EDGES = (0.0, 0.05, 0.1, 0.2, float("inf"))
DISTANCE_LABELS = ("< 5 cm", "5-10 cm", "10-20 cm", ">= 20 cm")
"""Bins of the distance to the goal before the move."""


def load_moves(
    sources: list[str], image_size: int, only_tasks: list[str] | None = None, crop: list[int] | None = None
) -> list[TaskFrames]:
    """The frames of move datasets, grouped by task, with the columns moves are made of."""
    return load_task_frames(sources, image_size, only_tasks, crop=crop, columns=MOVE_COLUMNS, kind="controller")


@dataclass
class Moves:
    """The moves of one task's move frames (``find_moves``): pairs of consecutive frame indices."""

    before: torch.Tensor
    """int64 (M,): the frame before each move."""
    after: torch.Tensor
    """int64 (M,): the frame after it (the next control step of the same trial)."""
    progress: np.ndarray
    """(M,) the true decrease of the distance to the goal, d[t-1] - d[t] (m)."""
    distance: np.ndarray
    """(M,) the distance to the goal before the move (m)."""
    robot_move: np.ndarray
    """(M, 3) the robot's displacement along the controller's axes."""
    object_move: np.ndarray
    """(M,) how far the object moved (m)."""
    episode: np.ndarray
    """(M,) the trial (episode key) of each move."""

    def __len__(self) -> int:
        return len(self.progress)

    @property
    def changed(self) -> np.ndarray:
        """Moves that changed the distance to the goal (by more than ``CHANGED_DISTANCE``)."""
        return np.abs(self.progress) > CHANGED_DISTANCE

    @property
    def still(self) -> np.ndarray:
        """Moves of the arm alone: the object still, the robot moved."""
        return (self.object_move < STILL_OBJECT) & (np.linalg.norm(self.robot_move, axis=1) > ARM_MOVED)


def find_moves(frames: TaskFrames) -> Moves:
    """Every pair of consecutive control steps of one trial in ``frames`` (loaded with ``load_moves``)."""
    columns = frames.columns
    step = columns["rollout_step"][:, 0]
    before = torch.nonzero((frames.episodes[1:] == frames.episodes[:-1]) & (step[1:] == step[:-1] + 1)).flatten()
    after = before + 1
    robot = columns["robot_position"].numpy()
    obj = columns["object_position"].numpy()
    distance = columns["success_distance"][:, 0].numpy()
    b, a = before.numpy(), after.numpy()
    return Moves(
        before=before,
        after=after,
        progress=distance[b] - distance[a],
        distance=distance[b],
        robot_move=robot[a] - robot[b],
        object_move=np.linalg.norm(obj[a] - obj[b], axis=1),
        episode=frames.episodes[b].numpy(),
    )


def move_signal_metrics(margin: np.ndarray, moves: Moves) -> dict:
    """A signal (R1 - R2 of each move, (M,)) scored the way the paper's controller uses it.

    - ``agreement``: share of the moves that changed the distance whose signal has the sign of the
      true change, and the same by move size and by distance to the goal;
    - ``still_abs_median`` / ``still_abs_p90``: the signal's size on moves of the arm alone, whose
      truth is 0: divided by a move of a few mm it swamps the approach term (eq. grad2);
      ``moving_abs_median``: its size on moves that moved the object, and ``still_to_moving``
      the ratio of the two medians (0 for a signal that is silent when only the arm moves);
    - ``progress_correlation``: mean over trials of the correlation of the accumulated signal with
      -distance (trials whose distance changed).
    """
    margin = np.asarray(margin, dtype=np.float64)
    changed = moves.changed & (margin != 0)
    right = np.sign(margin) == np.sign(moves.progress)
    still = moves.still
    moving = np.abs(moves.progress) > MOVING_OBJECT
    still_median = float(np.median(np.abs(margin[still]))) if still.any() else None
    moving_median = float(np.median(np.abs(margin[moving]))) if moving.any() else None
    metrics: dict = {
        "moves": len(moves),
        "agreement": float(right[changed].mean()) if changed.any() else None,
        "agreement_moves": int(changed.sum()),
        "agreement_by_size": binned_share(right, changed, np.abs(moves.progress), SIZE_EDGES, SIZE_LABELS),
        "agreement_by_distance": binned_share(right, changed, moves.distance, DISTANCE_EDGES, DISTANCE_LABELS),
        "still_moves": int(still.sum()),
        "still_abs_median": still_median,
        "still_abs_p90": float(np.quantile(np.abs(margin[still]), 0.9)) if still.any() else None,
        "moving_moves": int(moving.sum()),
        "moving_abs_median": moving_median,
        "still_to_moving": still_median / moving_median if still_median is not None and moving_median else None,
    }
    correlations = []
    for episode in np.unique(moves.episode):
        rows = moves.episode == episode
        accumulated = np.cumsum(margin[rows])
        progress = np.cumsum(moves.progress[rows])  # -distance, up to the trial's start
        if np.std(progress) > 1e-6 and np.std(accumulated) > 0:
            correlations.append(float(np.corrcoef(accumulated, progress)[0, 1]))
    metrics["progress_correlation"] = float(np.mean(correlations)) if correlations else None
    metrics["correlated_trials"] = len(correlations)
    return metrics


@torch.no_grad()
def move_margins(
    encode, frames: TaskFrames, moves: Moves, text_features: torch.Tensor, batch_size: int = 256
) -> np.ndarray:
    """R1 - R2 of every move: ``encode`` maps uint8 (B, 3, S, S) model inputs to image features."""
    used = torch.unique(torch.cat([moves.before, moves.after]))
    features = torch.zeros(len(frames), text_features.shape[-1])
    for start in range(0, len(used), batch_size):
        rows = used[start : start + batch_size]
        features[rows] = encode(frames.images[rows])
    return similarity_difference(features[moves.after], features[moves.before], text_features).numpy()
