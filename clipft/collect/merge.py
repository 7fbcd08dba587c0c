"""Merging datasets of one task (shards of ``--workers`` or ``--shard`` runs) with LeRobot's aggregation."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np

from clipft.collect.dataset import DatasetMeta, sort_stats
from clipft.collect.samples import load_samples


class MergeError(ValueError):
    """Datasets that cannot be merged into one (different settings, or overlapping rollouts)."""


def merge_datasets(sources: list[Path], destination: Path, repo_id: str, samples_target: int) -> None:
    """Merge finalized datasets of one task into ``destination`` with LeRobot's aggregation.

    Writes into a temporary sibling and swaps it in, so an interrupt leaves either the old
    destination or the complete merge, never a half-written dataset. ``destination`` may be
    one of ``sources`` (extending an existing dataset with new shards).
    """
    from lerobot.datasets.aggregate import aggregate_datasets

    metas = [DatasetMeta.read(source) for source in sources]
    first = metas[0]
    for source, meta in zip(sources, metas, strict=True):
        for key in ("task", "t1", "t2", "delta_y", "camera", "image_size", "view_size", "view_crop", "perturbation"):
            if getattr(meta, key) != getattr(first, key):
                raise MergeError(
                    f"cannot merge {source} into {destination}: its {key} is {getattr(meta, key)!r}, "
                    f"but {sources[0]} has {getattr(first, key)!r}"
                )
    seen: dict[int, Path] = {}
    for source in sources:
        for episode in np.unique(load_samples(source, ["rollout_episode"])["rollout_episode"]):
            if int(episode) in seen:
                raise MergeError(
                    f"cannot merge: {source} and {seen[int(episode)]} both hold rollout {int(episode)} (the same shard twice?)"
                )
            seen[int(episode)] = source
    recover_merge(destination)
    staging = destination.with_name(destination.name + ".merging")
    if staging.exists():
        shutil.rmtree(staging)
    # concatenate_data=False keeps every source file a file of its own (one per episode, as sealed):
    # packing them rereads and rewrites the growing destination file for each source file.
    aggregate_datasets(
        repo_ids=[repo_id] * len(sources),
        aggr_repo_id=repo_id,
        roots=list(sources),
        aggr_root=staging,
        concatenate_data=False,
    )
    merged = DatasetMeta(**{**first.__dict__, "samples_target": samples_target})
    merged.write(staging)
    sort_stats(staging)  # LeRobot's aggregation writes its keys in set order
    old = destination.with_name(destination.name + ".replaced")
    if destination.exists():
        os.replace(destination, old)
    os.replace(staging, destination)
    if old.exists():
        shutil.rmtree(old)


def recover_merge(destination: Path) -> None:
    """Undo a merge killed between its two renames: the previous ``destination`` comes back
    (the merge itself is redone from the shards, which are removed only after it)."""
    old = destination.with_name(destination.name + ".replaced")
    if old.exists() and not destination.exists():
        os.replace(old, destination)
    elif old.exists():
        shutil.rmtree(old)
