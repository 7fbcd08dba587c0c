"""clipft's LeRobot dataset schema, its metadata file, the dataset card and shard merging.

A collected dataset is an ordinary LeRobot v3.0 dataset (``LeRobotDataset(repo_id, root=DIR)``
loads it offline). What clipft needs beyond LeRobot's own metadata (the task's texts, the
threshold, camera, seeds, the resolved config) is written to ``meta/clipft.json`` beside
LeRobot's ``meta/info.json``, so it travels with the dataset to the Hub.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from clipft import __version__
from clipft.tasks import TaskSpec

CLIPFT_META = Path("meta") / "clipft.json"
"""Where clipft's own metadata lives inside a dataset root."""

IMAGE_KEY = "observation.image"
FPS = 10
"""Nominal frame rate recorded in LeRobot's metadata: the paper's 0.1 s control step."""
ROBOT_TYPE = "sawyer"


def dataset_features(image_size: int) -> dict:
    """LeRobot feature spec of a clipft sample."""

    def vector(size: int, names: list[str] | None = None) -> dict:
        return {"dtype": "float32", "shape": (size,), "names": names}

    xyz = ["x", "y", "z"]
    return {
        IMAGE_KEY: {"dtype": "image", "shape": (image_size, image_size, 3), "names": ["height", "width", "channel"]},
        "observation.state": vector(4, ["x", "y", "z", "gripper"]),
        "action": vector(4, ["dx", "dy", "dz", "gripper"]),
        "robot_position": vector(3, xyz),
        "object_position": vector(3, xyz),
        "target_position": vector(3, xyz),
        "y": vector(1),
        "y_previous": vector(1),
        "success_distance": vector(1),
        "success": {"dtype": "bool", "shape": (1,), "names": None},
        "metaworld_success": {"dtype": "bool", "shape": (1,), "names": None},
        "rollout_step": {"dtype": "int64", "shape": (1,), "names": None},
        "rollout_episode": {"dtype": "int64", "shape": (1,), "names": None},
    }


def sample_frame(
    *,
    image: np.ndarray,
    state: np.ndarray,
    action: np.ndarray,
    robot: np.ndarray,
    obj: np.ndarray,
    target: np.ndarray,
    y: float,
    y_previous: float,
    distance: float,
    success: bool,
    metaworld_success: bool,
    step: int,
    episode: int,
    task: str,
) -> dict:
    """One dataset frame in the schema of :func:`dataset_features` (``collect`` and ``record`` both
    build their samples here, so the schema lives in one place)."""
    return {
        IMAGE_KEY: image,
        "observation.state": np.asarray(state, dtype=np.float32),
        "action": np.asarray(action, dtype=np.float32),
        "robot_position": np.asarray(robot, dtype=np.float32),
        "object_position": np.asarray(obj, dtype=np.float32),
        "target_position": np.asarray(target, dtype=np.float32),
        "y": np.array([y], dtype=np.float32),
        "y_previous": np.array([y_previous], dtype=np.float32),
        "success_distance": np.array([distance], dtype=np.float32),
        "success": np.array([success], dtype=bool),
        "metaworld_success": np.array([metaworld_success], dtype=bool),
        "rollout_step": np.array([step], dtype=np.int64),
        "rollout_episode": np.array([episode], dtype=np.int64),
        "task": task,
    }


FEATURE_DOCS = {
    IMAGE_KEY: "camera image, uint8 HxWx3, exactly as the controller sees it at evaluation time",
    "observation.state": "end-effector (hand) position x, y, z in metres and gripper opening",
    "action": "behaviour-policy command: xyz mocap delta in [-1, 1] (x 0.01 m) and gripper effort",
    "robot_position": "end-effector (hand body) position, m",
    "object_position": "handle position, m",
    "target_position": "the handle's goal position, m",
    "y": "the paper's label y[k] = -||r_o - x_o[k]|| (3D handle-to-target distance, negated), m",
    "y_previous": "y[k-1] of the same rollout: every sample satisfies |y - y_previous| > delta_y",
    "success_distance": "handle-to-target distance along the handle's motion (the paper's success rule), m",
    "success": "success_distance <= the task's tolerance (drawer 0.03 m, door and window 0.05 m)",
    "metaworld_success": "MetaWorld's own info['success'] rule",
    "rollout_step": "control step k of the behaviour rollout (0 = first step after reset)",
    "rollout_episode": "global rollout index: seeds the rollout and picks its task variation",
}


REARRANGE_FEATURE_DOCS = {
    "observation.state": "robot position x, y, z in metres (the robot carries the object: = object_position) and 1.0",
    "action": "behaviour-policy command in [-1, 1] x the robot's limit: box (dx, dy) x 0.05 m; chair base "
    "(linear, angular velocity) x (0.5 m/s, 1 rad/s); then two unused entries",
    "robot_position": "robot position, m (the paper's assumption: the object's own, it is rigidly attached)",
    "object_position": "object position (red box; chair, 0.25 m ahead of the base's axle), m",
    "target_position": "the object's goal (next to the yellow box; the table's centre), m",
    "y": "the paper's label y[k] = -||r_o - x_o[k]|| (object-to-goal distance, negated), m",
    "success_distance": "box: distance to the adjacent position; chair: how far outside the table's edge, m",
    "success": "success_distance <= the task's tolerance (box 0.05 m; chair 0: inside the table's edge)",
    "metaworld_success": "the scene's own success flag (the same rule)",
}
"""Where clipft's rearrangement scenes (clipft.sim.rearrange) differ from ``FEATURE_DOCS``."""


class PngWriter:
    """Threaded PNG writer with LeRobot's image-writer interface, at zlib level 1.

    LeRobot writes dataset images synchronously at level 6 (~11 ms per 224x224 frame here);
    level 1 is ~4 ms for ~8% more bytes, still lossless, and the encoding overlaps rendering.
    """

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="clipft-png")
        self._pending: list[Future] = []

    def save_image(self, image, fpath: Path, compress_level: int = 1) -> None:
        from lerobot.datasets.image_writer import write_image

        self._pending.append(self._pool.submit(write_image, image, fpath, 1))

    def wait_until_done(self) -> None:
        pending, self._pending = self._pending, []
        for future in pending:
            future.result()

    def stop(self) -> None:
        self.wait_until_done()
        self._pool.shutdown()


@contextmanager
def sampled_image_statistics(frames_per_episode: int) -> Iterator[None]:
    """Compute LeRobot's per-episode image statistics from ``frames_per_episode`` evenly spaced frames.

    LeRobot decodes up to 100 frames of every episode for per-channel image statistics (mean,
    std, quantiles); on a 2-core CPU that was ~40% of collection time (one core: 33 -> 52
    samples/s with 10 frames). The statistics stay LeRobot's own computation, only on fewer
    frames, as LeRobot itself already subsamples long episodes. Non-image features are untouched.
    """
    import lerobot.datasets.lerobot_dataset as lerobot_dataset

    original = lerobot_dataset.compute_episode_stats

    def compute_episode_stats(episode_data: dict, features: dict, *args, **kwargs):
        thinned = dict(episode_data)
        for key, feature in features.items():
            paths = thinned.get(key)
            if feature["dtype"] in ("image", "video") and isinstance(paths, list) and len(paths) > frames_per_episode:
                indices = np.linspace(0, len(paths) - 1, frames_per_episode).round().astype(int)
                thinned[key] = [paths[index] for index in indices]
        return original(thinned, features, *args, **kwargs)

    lerobot_dataset.compute_episode_stats = compute_episode_stats
    try:
        yield
    finally:
        lerobot_dataset.compute_episode_stats = original


@dataclass
class DatasetMeta:
    """The contents of ``meta/clipft.json``."""

    task: str
    env_id: str
    t1: str
    t2: str
    delta_y: float
    camera: str
    image_size: int
    success_distance: float
    success_axes: list[int]
    seed: int
    samples_target: int
    """M for this dataset (this shard's share when the job is split with --shard)."""
    clipft_version: str = __version__
    source: str = "behaviour"
    """behaviour: thresholded samples of behaviour rollouts (``clipft collect``); controller: every
    control step of closed-loop trials, the controller's own moves (``clipft collect-moves``)."""
    config: dict = field(default_factory=dict)
    """The resolved collection config that produced (or last extended) the dataset."""

    @staticmethod
    def for_task(task: TaskSpec, config) -> DatasetMeta:
        return DatasetMeta(
            task=task.name,
            env_id=task.env_id,
            t1=task.t1,
            t2=task.t2,
            delta_y=config.threshold,
            camera=config.camera,
            image_size=config.image_size,
            success_distance=task.success_distance,
            success_axes=list(task.success_axes),
            seed=config.seed,
            samples_target=config.samples,
        )

    def write(self, root: Path) -> None:
        path = root / CLIPFT_META
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary = path.with_suffix(".json.tmp")
        temporary.write_text(json.dumps(self.__dict__, indent=2, sort_keys=True) + "\n")
        os.replace(temporary, path)  # atomic: an interrupt never leaves half a file

    @staticmethod
    def read(root: Path) -> DatasetMeta:
        path = root / CLIPFT_META
        if not path.is_file():
            raise FileNotFoundError(f"{root} is not a clipft dataset: {CLIPFT_META} is missing")
        return DatasetMeta(**json.loads(path.read_text()))


def repo_id_for(task_name: str) -> str:
    """Local LeRobot repo id of a task's dataset (the Hub id is chosen at push time)."""
    from clipft.tasks import REARRANGE_TASKS

    return f"clipft/sim-{task_name}" if task_name in REARRANGE_TASKS else f"clipft/metaworld-{task_name}"


def create_dataset(root: Path, task: TaskSpec, image_size: int):
    """A new, empty LeRobot dataset at ``root`` (which must not exist)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset.create(
        repo_id=repo_id_for(task.name),
        fps=FPS,
        features=dataset_features(image_size),
        root=root,
        robot_type=ROBOT_TYPE,
        use_videos=False,
    )
    dataset.image_writer = PngWriter()
    return dataset


def open_dataset(root: Path, task: TaskSpec):
    """Reopen a finalized dataset to append episodes to it."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset(repo_id_for(task.name), root=root)
    dataset.image_writer = PngWriter()
    return dataset


def load_samples(root: Path, columns: list[str]) -> dict[str, np.ndarray]:
    """Read non-image columns of a dataset straight from its parquet files (fast, no decoding)."""
    import pyarrow.parquet as parquet

    files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
    if not files:
        return {column: np.zeros((0,)) for column in columns}
    tables = [parquet.read_table(file, columns=columns) for file in files]
    result = {}
    for column in columns:
        values = [np.asarray(table.column(column).to_pylist()) for table in tables]
        result[column] = np.concatenate(values) if values else np.zeros((0,))
    return result


@dataclass(frozen=True)
class Coverage:
    """How the samples of a dataset cover the handle's range, in each direction."""

    samples: int
    towards: int
    """Samples whose y increased (the handle moved towards its goal)."""
    y_min: float
    y_max: float
    bin_edges: list[float]
    towards_per_bin: list[int]
    away_per_bin: list[int]

    @property
    def away(self) -> int:
        return self.samples - self.towards

    @property
    def bins_with_both_directions(self) -> int:
        return sum(1 for t, a in zip(self.towards_per_bin, self.away_per_bin, strict=True) if t and a)


def coverage(root: Path, bins: int = 10) -> Coverage:
    """Direction counts over ``bins`` equal-width bins of y (the card's table and ``clipft info``)."""
    return coverage_of(load_samples(root, ["y", "y_previous"]), bins)


def coverage_of(samples: dict[str, np.ndarray], bins: int = 10) -> Coverage:
    """``coverage`` of already loaded ``y`` and ``y_previous`` columns."""
    y = samples["y"].reshape(-1)
    towards = (y - samples["y_previous"].reshape(-1)) > 0
    if not len(y):
        return Coverage(0, 0, float("nan"), float("nan"), [], [], [])
    edges = np.linspace(y.min(), max(y.max(), y.min() + 1e-6), bins + 1)
    towards_counts, _ = np.histogram(y[towards], bins=edges)
    away_counts, _ = np.histogram(y[~towards], bins=edges)
    return Coverage(
        samples=len(y),
        towards=int(towards.sum()),
        y_min=float(y.min()),
        y_max=float(y.max()),
        bin_edges=[float(edge) for edge in edges],
        towards_per_bin=[int(count) for count in towards_counts],
        away_per_bin=[int(count) for count in away_counts],
    )


def write_card(root: Path, meta: DatasetMeta, total_frames: int, total_episodes: int) -> Path:
    """Write the dataset card README.md and the y-coverage histogram beside the data."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    samples = load_samples(root, ["y", "y_previous", "success"])
    y = samples["y"].reshape(-1)
    towards = (samples["y"] - samples["y_previous"]).reshape(-1) > 0
    figure, axis = plt.subplots(figsize=(6, 3.2), dpi=100)
    if len(y):
        bins = np.linspace(y.min(), max(y.max(), y.min() + 1e-6), 31)
        axis.hist([y[towards], y[~towards]], bins=bins, stacked=True, label=["towards the goal", "away from the goal"])
        axis.legend()
    axis.set_xlabel("y = -distance of the handle to its goal (m)")
    axis.set_ylabel("samples")
    axis.set_title(f"{meta.task}: {len(y)} samples")
    figure.tight_layout()
    histogram = root / "y_histogram.png"
    figure.savefig(histogram)
    plt.close(figure)

    from clipft.tasks import REARRANGE_TASKS

    rearrange = meta.task in REARRANGE_TASKS
    docs = {**FEATURE_DOCS, **REARRANGE_FEATURE_DOCS} if rearrange else FEATURE_DOCS
    feature_rows = "\n".join(f"| `{key}` | {doc} |" for key, doc in docs.items())
    source = "clipft's simulated twin of the paper's real-robot task" if rearrange else "MetaWorld's"
    spread = coverage_of(samples)
    coverage_rows = "\n".join(
        f"| {low:.3f} .. {high:.3f} | {towards_count} | {away_count} |"
        for low, high, towards_count, away_count in zip(
            spread.bin_edges[:-1], spread.bin_edges[1:], spread.towards_per_bin, spread.away_per_bin, strict=True
        )
    )
    towards_count = int(towards.sum())
    card = f"""---
license: apache-2.0
task_categories:
- robotics
tags:
- LeRobot
- clipft
- {"clipft-sim" if rearrange else "metaworld"}
configs:
- config_name: default
  data_files: data/*/*.parquet
---

# clipft {"simulated" if rearrange else "MetaWorld"} dataset: {meta.task}

Thresholded (image, y) samples of {source} `{meta.env_id}` for fine-tuning CLIP on motions
(paper: "CLIP feature-based randomized control using images and text for multiple tasks and
robots", Algorithm 1). A sample at rollout step k is kept only when |y[k] - y[k-1]| > delta_y,
with y = -||target - object||.

| | |
|---|---|
| task | `{meta.task}` (`{meta.env_id}`) |
| T1 (instruction) | {meta.t1} |
| T2 (opposite) | {meta.t2} |
| delta_y | {meta.delta_y} m |
| camera / image size | {meta.camera} / {meta.image_size}x{meta.image_size} |
| success rule | handle within {meta.success_distance} m of its target along axes {meta.success_axes} |
| samples / episodes | {total_frames} / {total_episodes} |
| samples moving towards / away from the goal | {towards_count} / {len(y) - towards_count} |
| y range | {f"{y.min():.3f} .. {y.max():.3f} m" if len(y) else "-"} |
| seed | {meta.seed} |
| clipft version | {meta.clipft_version} |

![distribution of y](y_histogram.png)

Samples per distance bin and direction (pairs of both orderings exist wherever both counts are non-zero):

| y bin (m) | towards the goal | away from the goal |
|---|---|---|
{coverage_rows}

## Load it

```python
from lerobot.datasets.lerobot_dataset import LeRobotDataset
dataset = LeRobotDataset("{repo_id_from_root(root)}", root="{root}")
```

clipft's metadata (texts, threshold, camera, seeds, the resolved collection config) is in
`meta/clipft.json`.

## Features

| key | meaning |
|---|---|
{feature_rows}

Reproduce: `clipft collect --task {meta.task} --samples {meta.samples_target} --threshold {meta.delta_y} --camera {meta.camera} --image-size {meta.image_size} --seed {meta.seed}`
"""
    path = root / "README.md"
    path.write_text(card)
    return path


def summarise(root: Path) -> str:
    """A human-readable summary of a dataset, loaded through plain lerobot (as users will)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from clipft.collect.integrity import check_dataset

    meta = DatasetMeta.read(root)
    check_dataset(root)
    dataset = LeRobotDataset(repo_id_for(meta.task), root=root)
    samples = load_samples(root, ["y", "y_previous", "success"])
    y = samples["y"].reshape(-1)
    spread = coverage_of(samples)
    towards = spread.towards
    first = dataset[0]
    lines = [
        f"{root}: LeRobot {dataset.meta.info['codebase_version']} dataset '{dataset.repo_id}'",
        f"  task {meta.task} ({meta.env_id}); T1 = {meta.t1!r}; T2 = {meta.t2!r}",
        f"  {dataset.num_frames} samples in {dataset.num_episodes} episodes (target M = {meta.samples_target}); delta_y = {meta.delta_y} m",
        f"  y from {y.min():.3f} to {y.max():.3f} m; {towards} samples moved towards the goal, {len(y) - towards} away; "
        f"{int(samples['success'].sum())} at success",
        f"  both directions present in {spread.bins_with_both_directions}/{len(spread.towards_per_bin)} equal-width bins of y; "
        f"towards per bin {spread.towards_per_bin}, away per bin {spread.away_per_bin}",
        f"  camera {meta.camera}, {meta.image_size}x{meta.image_size}; seed {meta.seed}; clipft {meta.clipft_version}",
        "  features: "
        + ", ".join(f"{key} {tuple(value.shape)}" for key, value in first.items() if hasattr(value, "shape")),
        f"  card: {root / 'README.md'}; y histogram: {root / 'y_histogram.png'}",
    ]
    return "\n".join(lines)


def repo_id_from_root(root: Path) -> str:
    info = json.loads((root / "meta" / "info.json").read_text()) if (root / "meta" / "info.json").is_file() else {}
    return info.get("repo_id", f"clipft/{root.name}")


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
        for key in ("task", "t1", "t2", "delta_y", "camera", "image_size"):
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
    aggregate_datasets(repo_ids=[repo_id] * len(sources), aggr_repo_id=repo_id, roots=list(sources), aggr_root=staging)
    merged = DatasetMeta(**{**first.__dict__, "samples_target": samples_target})
    merged.write(staging)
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
