"""clipft's LeRobot dataset: its schema, its metadata file ``meta/clipft.json``, creating and reopening it.

A collected dataset is an ordinary LeRobot v3.0 dataset (``LeRobotDataset(repo_id, root=DIR)``
loads it offline). What clipft needs beyond LeRobot's own metadata (the task's texts, the
threshold, camera, seeds, the resolved config) is written to ``meta/clipft.json`` beside
LeRobot's ``meta/info.json``, so it travels with the dataset to the Hub.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from clipft import __version__
from clipft.collect.writer import PngWriter
from clipft.tasks import TaskSpec

CLIPFT_META = Path("meta") / "clipft.json"
"""Where clipft's own metadata lives inside a dataset root."""

IMAGE_KEY = "observation.image"
FPS = 10
"""Nominal frame rate recorded in LeRobot's metadata: the paper's 0.1 s control step."""
ROBOT_TYPE = "sawyer"
VIDEO_BACKEND = "pyav"
"""clipft's datasets hold PNGs, no video: naming LeRobot's PyAV backend skips its probe of torchcodec,
which warns at length where FFmpeg's shared libraries are missing."""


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
    view_size: int = 0
    """0: the images are the whole ``image_size`` camera image. Else they are already a model's view
    of it, ``view_crop`` rendered at ``view_size`` (``clipft collect --view-size``): a model of that
    input size takes them as they are, with no crop or resize."""
    view_crop: list[int] = field(default_factory=list)
    """With view_size: the region of the camera image the images show (empty: all of it)."""
    perturbation: dict = field(default_factory=dict)
    """The domain randomisation of the images (``--perturbation``: each kind's level; empty: none): rollout e's
    perturbation is drawn from (seed, task, e) (``rollout_perturbation_seed``), so it is reproducible."""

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
            view_size=getattr(config, "view_size", 0),
            view_crop=list(getattr(config, "view_crop", None) or []),
            perturbation=perturbation_levels(getattr(config, "perturbation", None)),
        )

    def stored_size(self) -> int:
        """Side of the stored images: the view's size, else the camera image's."""
        return self.view_size or self.image_size

    def describe_perturbation(self) -> str:
        """The domain randomisation in words, e.g. 'camera middle, jpeg high', or 'none'."""
        return ", ".join(f"{kind} {level}" for kind, level in self.perturbation.items()) or "none"

    def describe_images(self) -> str:
        """The stored images in words, e.g. '224x224' or '112x112, crop [56, 28, 224, 196] of the 224-px camera image'."""
        size = f"{self.stored_size()}x{self.stored_size()}"
        if not self.view_size:
            return size
        region = f"crop {self.view_crop}" if self.view_crop else "all"
        return f"{size}, {region} of the {self.image_size}-px camera image (a model's view)"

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


def perturbation_levels(config) -> dict:
    """{kind: level} of the kinds a ``PerturbationConfig`` turns on (empty for None or all off)."""
    from clipft.sim.perturb import KINDS

    if config is None:
        return {}
    return {kind: getattr(config, kind) for kind in KINDS if getattr(config, kind) != "off"}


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
        video_backend=VIDEO_BACKEND,
    )
    dataset.writer.image_writer = PngWriter()
    return dataset


def open_dataset(root: Path, task: TaskSpec):
    """Reopen a finalized dataset to append episodes to it (LeRobot's ``resume``)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset.resume(repo_id_for(task.name), root=root, video_backend=VIDEO_BACKEND)
    dataset.writer.image_writer = PngWriter()
    return dataset


def sort_stats(root: Path) -> None:
    """Rewrite LeRobot's ``meta/stats.json`` of ``root`` with its keys sorted at every level.

    LeRobot's ``aggregate_stats`` orders the features as a set does, which Python's string hashing
    changes from run to run; sorted, two collections of the same spec write the same bytes. The
    file is written beside and swapped in, so a kill leaves the old file or the new one.
    """
    path = root / "meta" / "stats.json"
    if not path.is_file():
        return
    temporary = path.with_name(path.name + ".tmp")
    # LeRobot's own format (its write_json), keys sorted
    temporary.write_text(json.dumps(json.loads(path.read_text()), indent=4, ensure_ascii=False, sort_keys=True))
    os.replace(temporary, path)


def repo_id_from_root(root: Path) -> str:
    """The repo id recorded in a dataset's ``meta/info.json`` (``clipft/<folder>`` without one)."""
    info = json.loads((root / "meta" / "info.json").read_text()) if (root / "meta" / "info.json").is_file() else {}
    return info.get("repo_id", f"clipft/{root.name}")
