"""Which rollouts a dataset holds, which come next, and the rules for ``--resume``:
repairing what a killed run left and refusing a dataset collected with other settings.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from clipft.collect.config import CollectConfig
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
    for key, flag in flags.items():
        if getattr(meta, key) != getattr(expected, key):
            raise ConfigError(
                f"--resume: {root} was collected with {flag} {getattr(meta, key)!r}, this run asks for "
                f"{getattr(expected, key)!r}; use the same settings or another --output"
            )
    _check_rollout_knobs(root, meta.config or {}, cfg)


def _check_rollout_knobs(root: Path, saved: dict, cfg: CollectConfig) -> None:
    """Refuse a resume whose episode steps or behaviour knobs differ from those the dataset recorded
    (its ``config``; datasets collected before it was recorded are not checked): its rollouts would be
    of another kind than the stored ones."""
    from dataclasses import asdict

    recorded = [("--episode-steps", saved.get("episode_steps"), cfg.episode_steps)]
    wanted = asdict(cfg.behaviour)
    for name, value in sorted((saved.get("behaviour") or {}).items()):
        if name in wanted:
            recorded.append((f"--behaviour.{name.replace('_', '-')}", value, wanted[name]))
    for flag, value, asked in recorded:
        if value is not None and value != asked:
            raise ConfigError(
                f"--resume: {root} was collected with {flag} {value!r}, this run asks for {asked!r}; "
                "use the same settings or another --output"
            )
