"""Which rollouts a dataset holds, which come next, and the rules for ``--resume``:
repairing what a killed run left and refusing a dataset collected with other settings.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Iterator
from dataclasses import asdict
from pathlib import Path

import numpy as np

from clipft.collect.config import CollectConfig, rollout_knobs
from clipft.collect.dataset import CLIPFT_META, DatasetMeta
from clipft.collect.integrity import DatasetDamaged, inspect_dataset, repair_dataset
from clipft.collect.samples import load_samples
from clipft.errors import ConfigError
from clipft.tasks import TaskSpec


def stored_rollouts(root: Path) -> tuple[int, set[int]]:
    """(number of samples, rollout indices) held by a finalized dataset."""
    if not root.exists():
        return 0, set()
    column = load_samples(root, ["rollout_episode"])["rollout_episode"].reshape(-1)
    return len(column), {int(episode) for episode in np.unique(column)}


def episode_schedule(used: set[int], shard: tuple[int, int], worker: int, workers: int) -> Iterator[int]:
    """Rollout indices for one worker: owned by this machine's shard, after every used index.

    Shard i of N owns indices e with e % N == i; worker w of W takes every W-th of those.
    """
    shard_index, shard_count = shard
    start = max(used) + 1 if used else 0
    first = start + (shard_index - start) % shard_count
    candidate = first + worker * shard_count
    while True:
        yield candidate
        candidate += workers * shard_count


def repair_for_resume(root: Path) -> None:
    """Repair what a killed run left at ``root`` before ``--resume`` continues it.

    Damage to the last episode only (what a kill leaves) is repaired and logged; a dataset
    killed before its first episode was saved is removed (nothing was stored). Other damage
    is refused with :class:`DatasetDamaged` (the file and the repair command), nothing written.
    """
    if not (root / CLIPFT_META).is_file():
        if (root / "meta" / "info.json").is_file() and not any(root.glob("data/*/*.parquet")):
            shutil.rmtree(root)  # killed while LeRobot was creating it
            return
        raise DatasetDamaged(
            f"--resume: {root} is not a clipft dataset ({CLIPFT_META} is missing); choose another --output"
        )
    inspection = inspect_dataset(root)
    if inspection.ok:
        return
    if not inspection.tail_only:
        raise DatasetDamaged(inspection.message())
    if inspection.kept_episodes == 0:  # LeRobot cannot reopen a dataset without episodes
        shutil.rmtree(root)
        logging.getLogger(__name__).warning("%s: no episode had been saved; collecting it from the start", root)
        return
    repair = repair_dataset(root)
    logging.getLogger(__name__).warning(
        "%s was left unfinished (%s); kept %d episodes, %d samples; fixed %s",
        root,
        inspection.problems[0],
        repair.kept_episodes,
        repair.kept_frames,
        ", ".join(repair.removed) or "meta/info.json",
    )


def check_resumable(root: Path, task: TaskSpec, cfg: CollectConfig) -> None:
    meta = DatasetMeta.read(root)
    expected = DatasetMeta.for_task(task, cfg)
    flags = {
        "env_id": "--task",
        "t1": "--t1",
        "t2": "--t2",
        "delta_y": "--threshold",
        "camera": "--camera",
        "image_size": "--image-size",
        "view_size": "--view-size",
        "view_crop": "--view-crop",
        "seed": "--seed",
        "perturbation": "--perturbation",
    }
    compared = [(flag, getattr(meta, key), getattr(expected, key)) for key, flag in flags.items()]
    # the rollouts' length and behaviour knobs, where the dataset recorded its config (older ones did not)
    asked = rollout_knobs(asdict(cfg))
    compared += [(flag, value, asked[flag]) for flag, value in rollout_knobs(meta.config or {}).items()]
    for flag, stored, wanted in compared:
        if stored != wanted:
            raise ConfigError(
                f"--resume: {root} was collected with {flag} {stored!r}, this run asks for "
                f"{wanted!r}; use the same settings or another --output"
            )
