"""One rollout and the saving of rollouts into a LeRobot dataset (``fill_dataset``).

Rollout ``e`` is seeded by ``(seed, task, e)`` alone; each finished rollout is saved as one
episode and sealed (``clipft.collect.integrity``) before the next one is handed over.
"""

from __future__ import annotations

import dataclasses
import logging
import queue
import shutil
import threading
import zlib
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from clipft.collect.config import CollectConfig
from clipft.collect.dataset import DatasetMeta, create_dataset, open_dataset, sample_frame
from clipft.collect.integrity import seal_episode
from clipft.collect.resume import stored_rollouts
from clipft.collect.writer import episode_saving
from clipft.interrupt import StopRequest
from clipft.tasks import TaskSpec


def rollout_seed(seed: int, task: TaskSpec, episode: int) -> list[int]:
    """Seed sequence of rollout ``episode`` (stable across runs, processes and machines)."""
    return [seed, zlib.crc32(task.env_id.encode()), episode]


def rollout_perturbation_seed(seed: int, task: TaskSpec, episode: int) -> list[int]:
    """Seed sequence of rollout ``episode``'s perturbation of the images (``--perturbation``): its own
    stream, apart from the behaviour policy's, so turning it on leaves the rollouts' moves as they were."""
    return [seed, zlib.crc32(f"perturbation/{task.env_id}".encode()), episode]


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
    if cfg.perturbation.active:
        scene.perturb(rollout_perturbation_seed(cfg.seed, task, episode))
    policy.reset(observation)
    # y is stored as float32; deciding on the stored values keeps the rule exact in the data
    y_previous = float(np.float32(observation.y))
    for step in range(1, cfg.episode_steps + 1):
        if stop:
            return
        action = policy.act(observation)
        observation, _ = scene.step(action, evaluate=False)
        y = float(np.float32(observation.y))
        if abs(y - y_previous) > cfg.threshold:
            info = scene.evaluate(observation, action)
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
                if self.dataset.has_pending_frames():
                    self.dataset.clear_episode_buffer()
            finally:
                self._queue.task_done()

    def submit(self, frames: list[dict]) -> None:
        self._queue.join()  # the previous rollout is on disk before this one is handed over
        if self.error is not None:
            raise RuntimeError("saving an episode failed") from self.error
        self._queue.put(frames)

    def finish(self) -> None:
        """``close``, then, whatever happened, finalize the dataset (LeRobot's ``finalize`` stops
        its image writer too; the dataset stays valid with every saved episode)."""
        try:
            self.close()
        finally:
            self.dataset.finalize()

    def close(self) -> None:
        """Save every submitted rollout, stop the thread, and re-raise a saving error."""
        self._queue.put(self._DONE)
        self._thread.join()
        if self.error is not None:
            raise RuntimeError("saving an episode failed") from self.error


def collection_scene(task: TaskSpec, cfg: CollectConfig):
    """The scene a collection renders: the whole camera image, or with ``view_size`` only a model's
    view of it (its crop, straight at its input size, meshes simplified as on eval's fast path); each
    rollout perturbs it with ``--perturbation`` (``rollout``)."""
    from clipft.sim.metaworld_scene import FAST_MESH_CELL, ImageView
    from clipft.sim.scenes import make_scene

    options = {}
    if cfg.view_size:
        view = ImageView(camera_size=cfg.image_size, crop=tuple(cfg.view_crop), size=cfg.view_size)
        options = {"view": view, "mesh_cell": FAST_MESH_CELL}
    return make_scene(
        task,
        camera=cfg.camera,
        image_size=cfg.image_size,
        max_steps=cfg.episode_steps,
        perturbation=cfg.perturbation,
        **options,
    )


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
    stored, _ = stored_rollouts(root)
    if stored >= target:
        return stored
    scene = collection_scene(task, cfg)
    created = not root.exists()
    dataset = create_dataset(root, task, cfg.stored_size()) if created else open_dataset(root, task)
    meta = DatasetMeta.read(root) if (root / "meta" / "clipft.json").exists() else DatasetMeta.for_task(task, cfg)
    meta.config = dataclasses.asdict(cfg)
    meta.samples_target = target
    meta.write(root)
    with episode_saving(cfg.image_stats_frames):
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


def quiet_libraries() -> None:
    """Silence per-episode progress bars of the datasets library (clipft shows its own)."""
    import datasets

    datasets.disable_progress_bars()
    logging.getLogger("lerobot").setLevel(logging.WARNING)
