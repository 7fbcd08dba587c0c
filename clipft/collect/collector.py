"""``collect(cfg)``: the first half of the paper's Algorithm 1, writing LeRobot datasets.

For each task, behaviour rollouts are run over MetaWorld's task variations; a sample at step
k is logged only when |y[k] - y[k-1]| > delta_y (y = -||target - handle||) until the dataset
holds M samples. Each rollout is one LeRobot episode, saved into parquet files of its own
that are closed as soon as it ends (``clipft.collect.integrity``), so an interrupt (Ctrl-C,
SIGTERM, an exception) loses at most the rollout in progress and leaves a finalized dataset, and
a kill (kill -9, out of memory, power cut) loses at most that rollout and the one being saved;
``--resume`` repairs what a kill left and continues to exactly M samples. Rollout ``e`` is seeded by
``(seed, task, e)`` alone, so which rollouts exist is read back from the data
(``rollout_episode``) and no rollout is ever stored twice.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from clipft.collect.card import write_card
from clipft.collect.config import CollectConfig
from clipft.collect.dataset import CLIPFT_META, DatasetMeta
from clipft.collect.episodes import collection_scene, fill_dataset, quiet_libraries
from clipft.collect.merge import recover_merge
from clipft.collect.parallel import (
    collect_parallel,
    merge_leftover_shards,
    remove_empty_shards_folder,
    rollout_units,
    shard_target,
)
from clipft.collect.publish import push_dataset
from clipft.collect.resume import check_resumable, episode_schedule, repair_for_resume, stored_rollouts
from clipft.errors import ConfigError
from clipft.interrupt import StopRequest
from clipft.tasks import TaskSpec
from clipft.workers import resolve_workers, stop_event


@dataclass
class TaskResult:
    task: str
    root: Path
    samples: int
    episodes: int
    complete: bool


def collect(cfg: CollectConfig, progress_factory=None) -> list[TaskResult]:
    """Collect M thresholded samples for every task of ``cfg`` (see the module docstring)."""
    cfg.validate()
    quiet_libraries()
    tasks = cfg.tasks()
    _check_tasks_exist(tasks)
    shard_index, shard_count = cfg.shard_index_and_count()
    for task in tasks:
        root = cfg.task_root(task)
        if cfg.resume:
            recover_merge(root)
        if root.exists() and not cfg.resume:
            raise ConfigError(
                f"{root} already exists; pass --resume to continue it up to M samples, or choose another --output"
            )
        if root.exists():
            if (root / CLIPFT_META).is_file():
                check_resumable(root, task, cfg)
            repair_for_resume(root)
    _check_render_backend(tasks[0], cfg)

    from tqdm import tqdm

    results = []
    targets = {task.name: shard_target(cfg.samples, shard_index, shard_count) for task in tasks}
    for task in tasks:
        merge_leftover_shards(task, cfg, targets[task.name])  # left by a killed run with workers
    remove_empty_shards_folder(cfg)
    already = {task.name: stored_rollouts(cfg.task_root(task))[0] for task in tasks}
    units = rollout_units([targets[name] - already[name] for name in targets], cfg.episode_steps)
    cfg = dataclasses.replace(cfg, workers=resolve_workers(cfg.workers, units))  # recorded in meta/clipft.json
    total = sum(targets.values())
    factory = progress_factory or (lambda **kwargs: tqdm(**kwargs))
    with StopRequest(stop_event() if cfg.workers > 1 else None) as stop:
        progress = factory(
            total=total,
            initial=min(total, sum(min(already[n], targets[n]) for n in targets)),
            unit="sample",
            desc="collect",
            smoothing=0.1,
        )
        try:
            if cfg.workers > 1:
                progress.set_postfix_str(f"{len(tasks)} task(s), {cfg.workers} workers")
                collect_parallel(tasks, cfg, targets, stop, progress)
            for task in tasks if cfg.workers == 1 else []:
                if stop:
                    break
                root = cfg.task_root(task)
                progress.set_postfix_str(f"{task.name}, 1 worker")
                _, used = stored_rollouts(root)
                episodes = episode_schedule(used, (shard_index, shard_count), 0, 1)
                fill_dataset(root, task, cfg, targets[task.name], episodes, stop, progress.update)
        finally:
            progress.close()
            for task in tasks:
                root = cfg.task_root(task)
                if root.exists():
                    samples, used = stored_rollouts(root)
                    write_card(root, DatasetMeta.read(root), samples, len(used))
                    results.append(TaskResult(task.name, root, samples, len(used), samples >= targets[task.name]))
    if cfg.push_to_hub and not stop:
        for task in tasks:
            repo = cfg.push_to_hub if len(tasks) == 1 else f"{cfg.push_to_hub}-{task.name}"
            push_dataset(cfg.task_root(task), repo, private=cfg.private)
    return results


def _check_tasks_exist(tasks: list[TaskSpec]) -> None:
    from clipft.sim.metaworld_scene import metaworld_task_ids

    known = set(metaworld_task_ids())
    for task in tasks:
        if task.simulator == "metaworld" and task.env_id not in known:
            raise ConfigError(f"{task.env_id!r} is not a MetaWorld v3 task; known ids: {', '.join(sorted(known))}")


def _check_render_backend(task: TaskSpec, cfg: CollectConfig) -> None:
    """Open (and close) one renderer before anything is written, so a missing GL fails first."""
    scene = collection_scene(task, cfg)
    try:
        scene.open_renderer()
    finally:
        scene.close()
