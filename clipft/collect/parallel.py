"""Collection over ``cfg.workers`` processes: whole tasks per worker, or shards merged into one dataset."""

from __future__ import annotations

import dataclasses
import shutil
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from clipft.collect.config import CollectConfig
from clipft.collect.dataset import DatasetMeta, repo_id_for
from clipft.collect.episodes import fill_dataset, quiet_libraries
from clipft.collect.integrity import inspect_dataset, repair_dataset
from clipft.collect.merge import merge_datasets, recover_merge
from clipft.collect.resume import episode_schedule, stored_rollouts
from clipft.interrupt import StopRequest
from clipft.tasks import TaskSpec
from clipft.workers import run_workers

SHARDS_FOLDER = ".shards"
"""Per-worker partial datasets live in OUTPUT/.shards/<task>/ until they are merged."""


def shard_target(total: int, index: int, count: int) -> int:
    """Samples owned by part ``index`` of ``count`` when ``total`` is split as evenly as possible."""
    return total // count + (1 if index < total % count else 0)


def rollout_units(remaining: list[int], episode_steps: int) -> int:
    """Units of work a run can split over workers: the fewest rollouts that the ``remaining`` samples
    of its tasks need (a rollout gives at most one sample per step)."""
    return sum(-(-max(count, 0) // episode_steps) for count in remaining)


@dataclass(frozen=True)
class ShardDone:
    """A worker's report: its shard of ``task`` is finalized (filled, or cut short by a stop)."""

    task: str
    worker: int


@dataclass(frozen=True)
class ShardJob:
    """One worker's share of one task: fill ``root`` to ``target`` samples after the ``used`` rollouts.

    ``whole``: the whole task, into its own dataset with the one-worker rollout schedule (the data
    of ``--workers 1``, nothing to merge); otherwise a shard, every ``workers``-th rollout."""

    task: TaskSpec
    root: str
    target: int
    used: tuple[int, ...]
    whole: bool = False


def plan_jobs(tasks: list[TaskSpec], cfg: CollectConfig, targets: dict[str, int]) -> list[list[ShardJob]]:
    """Each worker's jobs, in order: its shard of each task that is split, then its whole tasks.

    Of the tasks with samples to collect, all but ``len % cfg.workers`` go whole to one worker each
    (the largest first, to the least loaded worker), so a six-task run on two workers merges
    nothing. The others, the largest (the first in task order among equals), are split evenly over
    all workers, so that no worker sits idle while one collects a task alone; they come first, so
    their shards are merged while the workers go on with their whole tasks.
    """
    pending = []
    for task in tasks:
        stored, used = stored_rollouts(cfg.task_root(task))
        if targets[task.name] > stored:
            pending.append((task, targets[task.name] - stored, tuple(sorted(used))))
    by_size = sorted(pending, key=lambda item: -item[1])  # stable: task order among equals
    split = {item[0].name for item in by_size[: len(pending) % cfg.workers]}
    jobs: list[list[ShardJob]] = [[] for _ in range(cfg.workers)]
    for task, remaining, used in pending:
        if task.name in split:
            for worker in range(cfg.workers):
                share = shard_target(remaining, worker, cfg.workers)
                if share:
                    root = _shard_folder(cfg, task) / f"worker-{worker}"
                    jobs[worker].append(ShardJob(task, str(root), share, used))
    whole: list[list[ShardJob]] = [[] for _ in range(cfg.workers)]
    load = [0] * cfg.workers
    for task, remaining, used in by_size:
        if task.name not in split:
            worker = load.index(min(load))
            load[worker] += remaining
            whole[worker].append(ShardJob(task, str(cfg.task_root(task)), targets[task.name], used, whole=True))
    order = {task.name: index for index, task in enumerate(tasks)}
    for worker_jobs, worker_whole in zip(jobs, whole, strict=True):
        worker_jobs.extend(sorted(worker_whole, key=lambda job: order[job.task.name]))
    return jobs


class BackgroundMerges:
    """Merges run one at a time in a thread, so the parent keeps reading the workers' progress
    (a task's merge takes seconds to a minute) while it merges the task they finished."""

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="clipft-merge")
        self._futures: list[Future] = []

    def submit(self, merge: Callable[[], None]) -> None:
        """Queue ``merge``; first re-raise the error of a merge that failed (the caller stops the workers)."""
        self.raise_failed()
        self._futures.append(self._pool.submit(merge))

    def raise_failed(self) -> None:
        for future in self._futures:
            if future.done() and future.exception() is not None:
                raise future.exception()

    def wait(self) -> None:
        """Wait for every queued merge; a failed one is left for the caller to retry."""
        self._pool.shutdown(wait=True)


def _worker(jobs: list[ShardJob], worker: int, stop: StopRequest, report, cfg: CollectConfig) -> None:
    """One collection process (``clipft.workers``, spawned once per run): fills its shard of every task."""
    quiet_libraries()
    for job in jobs:
        if stop:
            break
        worker_index, workers = (0, 1) if job.whole else (worker, cfg.workers)
        episodes = episode_schedule(set(job.used), cfg.shard_index_and_count(), worker_index, workers)
        fill_dataset(Path(job.root), job.task, cfg, job.target, episodes, stop, report)
        report(ShardDone(job.task.name, worker))


def _shard_folder(cfg: CollectConfig, task: TaskSpec) -> Path:
    return Path(cfg.output) / SHARDS_FOLDER / task.name


def collect_parallel(
    tasks: list[TaskSpec], cfg: CollectConfig, targets: dict[str, int], stop: StopRequest, progress
) -> None:
    """Collect every task with ``cfg.workers`` processes (started once), as ``plan_jobs`` splits them.

    A whole task is written straight into OUTPUT/<task>. A split task's worker w fills
    OUTPUT/.shards/<task>/worker-w; once every worker has finished it, the parent merges the shards
    into OUTPUT/<task> with LeRobot's aggregation, in a thread, while the workers go on; whatever is
    left (or failed) is merged when the workers end (normally, on an interrupt, or on an error).
    Shards left by a killed run were merged before (``collect``).
    """
    jobs = plan_jobs(tasks, cfg, targets)
    running: dict[str, set[int]] = {task.name: set() for task in tasks}  # workers still filling a part of it
    split = set()  # tasks collected as shards: the only ones to merge as the workers go
    for worker, worker_jobs in enumerate(jobs):
        for job in worker_jobs:
            running[job.task.name].add(worker)
            if not job.whole:
                split.add(job.task.name)
    if not any(jobs):
        return
    by_name = {task.name: task for task in tasks}

    def merge_task(task: TaskSpec) -> None:
        root = cfg.task_root(task)
        merge_leftover_shards(task, cfg, targets[task.name])  # nothing left to do for a task merged already
        if root.exists():  # record the run that last extended the dataset
            meta = DatasetMeta.read(root)
            meta.config = dataclasses.asdict(cfg)
            meta.write(root)

    merges = BackgroundMerges()

    def shard_done(message: ShardDone) -> None:
        running[message.task].discard(message.worker)
        if not running[message.task] and message.task in split and not stop:
            merges.submit(lambda task=by_name[message.task]: merge_task(task))

    def merge_shards() -> None:
        merges.wait()
        for task in tasks:  # a merged task has no shards left; a failed merge is retried (and raises)
            merge_task(task)
        remove_empty_shards_folder(cfg)

    run_workers(
        _worker,
        jobs,
        stop,
        progress,
        args=(cfg,),
        finish=merge_shards,
        on_message=shard_done,
        name="collection",
        kept=f"their completed rollouts were kept in {cfg.output}",
    )


def merge_leftover_shards(task: TaskSpec, cfg: CollectConfig, target: int) -> None:
    """Merge worker shards (from this or an interrupted earlier run) into OUTPUT/<task>, whatever
    the worker count of this run (a resume may run on fewer workers than the run that was killed).

    Shards of a killed run are repaired first; shards whose rollouts the dataset already holds
    (a run killed after merging, before removing them) are skipped. OUTPUT/.shards itself stays
    (workers may be creating their next task's shards in it): ``remove_empty_shards_folder``.
    """
    root, shard_folder = cfg.task_root(task), _shard_folder(cfg, task)
    recover_merge(root)
    if not shard_folder.exists():
        return
    merged = stored_rollouts(root)[1]
    shards = []
    for path in sorted(shard_folder.iterdir()):
        if not (path / "meta" / "clipft.json").exists() or not any(path.glob("data/*/*.parquet")):
            continue
        if not inspect_dataset(path).ok and repair_dataset(path).kept_episodes == 0:
            continue
        samples, rollouts = stored_rollouts(path)
        if samples and not rollouts <= merged:
            shards.append(path)
    if shards:
        sources = ([root] if root.exists() else []) + shards
        merge_datasets(sources, root, repo_id_for(task.name), samples_target=target)
    shutil.rmtree(shard_folder)


def remove_empty_shards_folder(cfg: CollectConfig) -> None:
    """Remove OUTPUT/.shards once no task's shards are left in it."""
    shards = Path(cfg.output) / SHARDS_FOLDER
    if shards.is_dir() and not any(shards.iterdir()):
        shards.rmdir()
