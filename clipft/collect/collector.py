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
import logging
import queue
import shutil
import threading
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from clipft.collect.config import CollectConfig
from clipft.collect.dataset import (
    CLIPFT_META,
    DatasetMeta,
    create_dataset,
    load_samples,
    merge_datasets,
    open_dataset,
    recover_merge,
    repo_id_for,
    sample_frame,
    sampled_image_statistics,
    write_card,
)
from clipft.collect.integrity import DatasetDamaged, inspect_dataset, repair_dataset, seal_episode
from clipft.errors import ConfigError
from clipft.interrupt import StopRequest
from clipft.tasks import TaskSpec
from clipft.workers import run_workers, stop_event

SHARDS_FOLDER = ".shards"
"""Per-worker partial datasets live in OUTPUT/.shards/<task>/ until they are merged."""


@dataclass
class TaskResult:
    task: str
    root: Path
    samples: int
    episodes: int
    complete: bool


def rollout_seed(seed: int, task: TaskSpec, episode: int) -> list[int]:
    """Seed sequence of rollout ``episode`` (stable across runs, processes and machines)."""
    return [seed, zlib.crc32(task.env_id.encode()), episode]


def behaviour_policy(task: TaskSpec, cfg: CollectConfig, episode: int):
    """The behaviour policy of rollout ``episode``, seeded by (seed, task, episode) alone."""
    from clipft.collect.behaviour import BehaviourPolicy

    return BehaviourPolicy(task, np.random.default_rng(rollout_seed(cfg.seed, task, episode)), cfg.behaviour)


def rollout(scene, policy, task: TaskSpec, cfg: CollectConfig, episode: int, stop: StopRequest) -> Iterator[dict]:
    """Run rollout ``episode`` with ``policy`` and yield its thresholded samples as LeRobot frames.

    The sample at step k holds the image, positions and y after the k-th action (the action
    stored is that k-th action) and y[k-1] as ``y_previous``.
    """
    from clipft.sim.metaworld_scene import Variation

    observation = scene.reset(Variation.for_episode(cfg.seed, episode))
    policy.reset(observation)
    # y is stored as float32; deciding on the stored values keeps the rule exact in the data
    y_previous = float(np.float32(observation.y))
    for step in range(1, cfg.episode_steps + 1):
        if stop:
            return
        action = policy.act(observation)
        observation, info = scene.step(action)
        y = float(np.float32(observation.y))
        if abs(y - y_previous) > cfg.threshold:
            distance = scene.success_distance(observation)
            yield sample_frame(
                image=scene.render(),
                state=np.append(observation.robot_position, observation.gripper_opening),
                action=action,
                robot=observation.robot_position,
                obj=observation.object_position,
                target=observation.target_position,
                y=y,
                y_previous=y_previous,
                distance=distance,
                success=distance <= task.success_distance,
                metaworld_success=bool(info.get("success", False)),
                step=step,
                episode=episode,
                task=task.t1,
            )
        y_previous = y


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


class EpisodeWriter:
    """A background thread that owns the LeRobot dataset and saves finished rollouts.

    Rendering and physics run in the caller's thread while the previous rollout is PNG-encoded,
    summarised and written to parquet here; both release the GIL for most of their work, so
    one collection process keeps two cores busy. ``submit`` waits until the previous rollout is
    saved and sealed, so a kill loses at most the rollout being saved and the one being run.
    """

    _DONE = object()

    def __init__(self, dataset, on_saved: Callable[[int], None]):
        self.dataset = dataset
        self.on_saved = on_saved
        self.error: BaseException | None = None
        self._queue: queue.Queue = queue.Queue()
        self._thread = threading.Thread(target=self._run, name="clipft-episode-writer", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while (frames := self._queue.get()) is not self._DONE:
            try:
                if self.error is None:
                    for frame in frames:
                        self.dataset.add_frame(frame)
                    self.dataset.save_episode()
                    seal_episode(self.dataset)
                    self.on_saved(len(frames))
            except BaseException as error:  # surfaced to the caller by submit()/close()
                self.error = error
                if self.dataset.episode_buffer is not None and self.dataset.episode_buffer["size"] > 0:
                    self.dataset.clear_episode_buffer()
            finally:
                self._queue.task_done()

    def submit(self, frames: list[dict]) -> None:
        self._queue.join()  # the previous rollout is on disk before this one is handed over
        if self.error is not None:
            raise RuntimeError("saving an episode failed") from self.error
        self._queue.put(frames)

    def finish(self) -> None:
        """``close``, then, whatever happened, stop the dataset's image writer and finalize it
        (the dataset stays valid with every saved episode)."""
        try:
            self.close()
        finally:
            self.dataset.image_writer.stop()
            self.dataset.image_writer = None
            self.dataset.finalize()

    def close(self) -> None:
        """Save every submitted rollout, stop the thread, and re-raise a saving error."""
        self._queue.put(self._DONE)
        self._thread.join()
        if self.error is not None:
            raise RuntimeError("saving an episode failed") from self.error


def fill_dataset(
    root: Path,
    task: TaskSpec,
    cfg: CollectConfig,
    target: int,
    episodes: Iterator[int],
    stop: StopRequest,
    on_samples: Callable[[int], None],
) -> int:
    """Append rollouts to the dataset at ``root`` (created if missing) until it holds ``target`` samples.

    Always finalizes: after an interrupt or an error the dataset holds every completed rollout
    (the rollout in progress is dropped; resuming re-runs it from its seed). Returns the
    number of samples in the dataset.
    """
    from clipft.sim.scenes import make_scene

    stored, _ = stored_rollouts(root)
    if stored >= target:
        return stored
    scene = make_scene(task, camera=cfg.camera, image_size=cfg.image_size, max_steps=cfg.episode_steps)
    created = not root.exists()
    dataset = create_dataset(root, task, cfg.image_size) if created else open_dataset(root, task)
    meta = DatasetMeta.read(root) if (root / "meta" / "clipft.json").exists() else DatasetMeta.for_task(task, cfg)
    meta.config = dataclasses.asdict(cfg)
    meta.samples_target = target
    meta.write(root)
    with sampled_image_statistics(cfg.image_stats_frames):
        writer = EpisodeWriter(dataset, on_samples)
        planned = stored
        try:
            while planned < target and not stop:
                episode = next(episodes)
                frames = []
                for frame in rollout(scene, behaviour_policy(task, cfg, episode), task, cfg, episode, stop):
                    frames.append(frame)
                    if planned + len(frames) >= target:
                        break  # truncate the last rollout so the dataset holds exactly M samples
                if stop:
                    break
                if frames:
                    writer.submit(frames)
                    planned += len(frames)
        finally:
            try:
                writer.finish()
            finally:
                scene.close()
                if created and stored_rollouts(root)[0] == 0:
                    shutil.rmtree(root)  # stopped before the first rollout ended: nothing to keep
    return stored_rollouts(root)[0]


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


def _check_resumable(root: Path, task: TaskSpec, cfg: CollectConfig) -> None:
    meta = DatasetMeta.read(root)
    expected = DatasetMeta.for_task(task, cfg)
    flags = {
        "env_id": "--task",
        "t1": "--t1",
        "t2": "--t2",
        "delta_y": "--threshold",
        "camera": "--camera",
        "image_size": "--image-size",
        "seed": "--seed",
    }
    for key, flag in flags.items():
        if getattr(meta, key) != getattr(expected, key):
            raise ConfigError(
                f"--resume: {root} was collected with {flag} {getattr(meta, key)!r}, this run asks for "
                f"{getattr(expected, key)!r}; use the same settings or another --output"
            )


def shard_target(total: int, index: int, count: int) -> int:
    """Samples owned by part ``index`` of ``count`` when ``total`` is split as evenly as possible."""
    return total // count + (1 if index < total % count else 0)


@dataclass(frozen=True)
class ShardJob:
    """One worker's share of one task: fill ``root`` to ``target`` samples after the ``used`` rollouts."""

    task: TaskSpec
    root: str
    target: int
    used: tuple[int, ...]


def _worker(jobs: list[ShardJob], worker: int, stop: StopRequest, report, cfg: CollectConfig) -> None:
    """One collection process (``clipft.workers``, spawned once per run): fills its shard of every task."""
    quiet_libraries()
    for job in jobs:
        if stop:
            break
        episodes = episode_schedule(set(job.used), cfg.shard_index_and_count(), worker, cfg.workers)
        fill_dataset(Path(job.root), job.task, cfg, job.target, episodes, stop, report)


def _shard_folder(cfg: CollectConfig, task: TaskSpec) -> Path:
    return Path(cfg.output) / SHARDS_FOLDER / task.name


def _collect_parallel(
    tasks: list[TaskSpec], cfg: CollectConfig, targets: dict[str, int], stop: StopRequest, progress
) -> None:
    """Collect every task with ``cfg.workers`` processes (started once), then merge each task's shards.

    Worker w fills OUTPUT/.shards/<task>/worker-w for each task in turn; the shards are merged
    into OUTPUT/<task> with LeRobot's aggregation when the workers end (normally, on an
    interrupt, or on an error). Shards left by a killed run are merged first on --resume.
    """
    jobs: list[list[ShardJob]] = [[] for _ in range(cfg.workers)]
    for task in tasks:
        root, shard_folder = cfg.task_root(task), _shard_folder(cfg, task)
        _merge_leftover_shards(task, root, shard_folder, targets[task.name])
        stored, used = stored_rollouts(root)
        remaining = targets[task.name] - stored
        for worker in range(cfg.workers):
            share = shard_target(max(remaining, 0), worker, cfg.workers)
            if share:
                shard_root = shard_folder / f"worker-{worker}"
                jobs[worker].append(ShardJob(task, str(shard_root), share, tuple(sorted(used))))
    if not any(jobs):
        return

    def merge_shards() -> None:
        for task in tasks:
            root = cfg.task_root(task)
            _merge_leftover_shards(task, root, _shard_folder(cfg, task), targets[task.name])
            if root.exists():  # record the run that last extended the dataset
                meta = DatasetMeta.read(root)
                meta.config = dataclasses.asdict(cfg)
                meta.write(root)

    run_workers(
        _worker,
        jobs,
        stop,
        progress,
        args=(cfg,),
        finish=merge_shards,
        name="collection",
        kept=f"their completed rollouts were kept in {cfg.output}",
    )


def _merge_leftover_shards(task: TaskSpec, root: Path, shard_folder: Path, target: int) -> None:
    """Merge worker shards (from this or an interrupted earlier run) into ``root``.

    Shards of a killed run are repaired first; shards whose rollouts ``root`` already holds
    (a run killed after merging, before removing them) are skipped.
    """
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
    if not any(shard_folder.parent.iterdir()):
        shard_folder.parent.rmdir()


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
                _check_resumable(root, task, cfg)
            repair_for_resume(root)
    _check_render_backend(tasks[0], cfg)

    from tqdm import tqdm

    results = []
    targets = {task.name: shard_target(cfg.samples, shard_index, shard_count) for task in tasks}
    already = {task.name: stored_rollouts(cfg.task_root(task))[0] for task in tasks}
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
                _collect_parallel(tasks, cfg, targets, stop, progress)
            for task in tasks if cfg.workers == 1 else []:
                if stop:
                    break
                root = cfg.task_root(task)
                progress.set_postfix_str(task.name)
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


def quiet_libraries() -> None:
    """Silence per-episode progress bars of the datasets library (clipft shows its own)."""
    import datasets

    datasets.disable_progress_bars()
    logging.getLogger("lerobot").setLevel(logging.WARNING)


def _check_tasks_exist(tasks: list[TaskSpec]) -> None:
    from clipft.sim.metaworld_scene import metaworld_task_ids

    known = set(metaworld_task_ids())
    for task in tasks:
        if task.simulator == "metaworld" and task.env_id not in known:
            raise ConfigError(f"{task.env_id!r} is not a MetaWorld v3 task; known ids: {', '.join(sorted(known))}")


def _check_render_backend(task: TaskSpec, cfg: CollectConfig) -> None:
    """Open (and close) one renderer before anything is written, so a missing GL fails first."""
    from clipft.sim.scenes import make_scene

    scene = make_scene(task, camera=cfg.camera, image_size=cfg.image_size, max_steps=cfg.episode_steps)
    try:
        scene.open_renderer()
    finally:
        scene.close()


def push_dataset(root: Path, repo_id: str, private: bool = False) -> None:
    """Publish a finalized dataset with LeRobot's ``push_to_hub`` (card text from clipft's README.md)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    meta = DatasetMeta.read(root)
    dataset = LeRobotDataset(repo_id_for(meta.task), root=root)
    dataset.repo_id = repo_id
    card = (root / "README.md").read_text().split("---\n", 2)[-1]
    dataset.push_to_hub(tags=["clipft", "metaworld", meta.task], private=private, dataset_description=card)
