"""Typed configuration of ``clipft collect`` (draccus: YAML keys and flags are these fields)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from clipft.errors import ConfigError
from clipft.sim.perturb import PerturbationConfig
from clipft.tasks import TaskSpec, resolve_tasks

Camera = Literal["corner4", "corner", "corner2", "corner3", "topview", "behindGripper", "gripperPOV"]

MIN_IMAGE_SIZE = 32
MAX_IMAGE_SIZE = 1024


@dataclass
class BehaviourConfig:
    """Knobs of the behaviour policy that drives collection (clipft.collect.behaviour)."""

    action_noise: float = 0.15
    """Std of Gaussian noise added to the xyz motion command (command range [-1, 1])."""
    reversal_probability: float = 0.01
    """Per-step probability of reversing early once the handle moves (partial strokes)."""
    end_dwell_steps: int = 5
    """Steps spent at an end of the handle's range before reversing."""
    phase_step_limit: int = 150
    """A phase that has not reached its end after this many steps is reversed anyway."""
    end_tolerance: float = 0.01
    """Distance (m, along the handle's motion) at which an end of the range counts as reached."""
    stall_steps: int = 8
    """The handle counts as stalled (at an end) after this many steps with little travel..."""
    stall_distance: float = 0.002
    """...namely less than this travel (m) along its motion."""
    retreat_height: float = 0.15
    """At each reversal the hand first rises this far (m) above the handle."""
    start_away: float = 0.0
    """Probability that a rollout starts with the away phase instead of towards the goal (0: always
    towards, every dataset before it)."""
    away_overshoot: float = 0.0
    """The away phase aims this far (m) beyond the rollout's start, along the line from the goal through
    it (0: at the start). With both, the data hold the object leaving the camera's view, which rollouts
    between the start and the goal never show."""

    def validate(self) -> None:
        if self.action_noise < 0:
            raise ConfigError(f"behaviour.action_noise must be >= 0, got {self.action_noise}")
        if not 0 <= self.start_away <= 1:
            raise ConfigError(f"behaviour.start_away must be a probability in [0, 1], got {self.start_away}")
        if self.away_overshoot < 0:
            raise ConfigError(f"behaviour.away_overshoot must be >= 0 (m), got {self.away_overshoot}")
        if not 0 <= self.reversal_probability <= 1:
            raise ConfigError(f"behaviour.reversal_probability must be in [0, 1], got {self.reversal_probability}")
        for name in ("end_dwell_steps", "phase_step_limit", "stall_steps"):
            if getattr(self, name) < 1:
                raise ConfigError(f"behaviour.{name} must be >= 1, got {getattr(self, name)}")


@dataclass
class CollectConfig:
    """Roll out MetaWorld tasks and log thresholded (image, -distance) samples as LeRobot datasets.

    Example: clipft collect --task window-open --samples 4000 --output outputs/datasets
    """

    task: str = "window-open"
    """Task(s): a short name (drawer-open), a comma list, 'all' (the paper's six), or a MetaWorld v3 id with --t1/--t2."""
    samples: int = 4000
    """M: samples to collect per task (paper Algorithm 1); the paper used 1e5 images over six tasks."""
    output: str = "outputs/datasets"
    """Folder that receives one LeRobot dataset per task, at OUTPUT/<task>."""
    threshold: float = 0.001
    """delta_y (m): a sample at step k is kept only when |y[k] - y[k-1]| > delta_y."""
    image_size: int = 224
    """Square image side in pixels."""
    camera: Camera = "corner4"
    """MetaWorld camera (corner* images are flipped upright)."""
    view_size: int = 0
    """Store each image as one model sees it, rendered straight at this input size: ``view_crop`` of
    the ``image_size`` camera image, with simplified meshes (as ``clipft eval``'s fast_render), so a
    model of this size trains on the images as they are. 0: the whole camera image at ``image_size``
    (every dataset before it). MetaWorld tasks only."""
    view_crop: list[int] = field(default_factory=list)
    """With view_size: [left, top, right, bottom], the region of the ``image_size`` camera image (in
    its pixels) stored, as a model's image_crop; empty: all of it."""
    seed: int = 1000
    """Base seed: rollout e uses variation (e mod 50) of MT1(seed + floor(e / 50)). Evaluation starts at seed 0, so the default keeps collection variations disjoint from it."""
    episode_steps: int = 400
    """Control steps per behaviour rollout (each rollout is one LeRobot episode)."""
    image_stats_frames: int = 10
    """Frames per episode from which LeRobot's per-channel image statistics are computed (LeRobot samples up to 100, about 40 percent of collection time on a CPU)."""
    workers: int = 0
    """Processes collecting in parallel: whole tasks each (the rollouts of one worker); when the tasks
    do not divide evenly, the largest left over split into shards merged into one dataset. 0: one per
    available core, at most one per rollout's worth (episode_steps samples) the run still needs, so one
    for a run that fits in one rollout. Which rollouts a split task stores depends on the count: give
    the same number to repeat a dataset exactly."""
    shard: str = "0/1"
    """'i/N': this machine's part (0 <= i < N) of a job split over N machines; merge the outputs with `clipft merge`."""
    resume: bool = False
    """Continue existing datasets in OUTPUT up to M samples (without it an existing dataset is an error)."""
    t1: str | None = None
    """Instruction text T1 for a task outside the table (with --t2)."""
    t2: str | None = None
    """Opposite text T2 for a task outside the table (with --t1)."""
    push_to_hub: str | None = None
    """Hub repo id to publish to (one task: exactly this id; several: ID-<task>)."""
    private: bool = False
    """Create the Hub repo private."""
    behaviour: BehaviourConfig = field(default_factory=BehaviourConfig)
    """Behaviour-policy settings."""
    perturbation: PerturbationConfig = field(default_factory=PerturbationConfig)
    """Domain randomisation: each rollout's images perturbed as clipft eval's (camera pose, light, colours,
    distractors, noise, blur, jpeg; off, low, middle or high), drawn from the rollout's seed. All off: as before."""

    def tasks(self) -> list[TaskSpec]:
        return resolve_tasks(self.task, self.t1, self.t2)

    def shard_index_and_count(self) -> tuple[int, int]:
        return parse_shard(self.shard)

    def task_root(self, task: TaskSpec) -> Path:
        return Path(self.output) / task.name

    def stored_size(self) -> int:
        """Side of the stored images: the view's size, else the camera image's."""
        return self.view_size or self.image_size

    def check_view(self) -> None:
        """``view_size`` and ``view_crop``: a size the camera image can give, a crop inside it, a task
        whose scene renders views."""
        if self.view_size and not MIN_IMAGE_SIZE <= self.view_size <= self.image_size:
            raise ConfigError(
                f"--view-size must be 0 (the whole camera image) or between {MIN_IMAGE_SIZE} and --image-size "
                f"{self.image_size} pixels, got {self.view_size}"
            )
        if self.view_crop and not self.view_size:
            raise ConfigError("--view-crop needs --view-size, the input size of the model that sees the crop")
        crop, side = self.view_crop, self.image_size
        if crop and (len(crop) != 4 or not (0 <= crop[0] < crop[2] <= side and 0 <= crop[1] < crop[3] <= side)):
            raise ConfigError(
                f"--view-crop {list(crop)} must be [left, top, right, bottom] inside the {side}-px camera image "
                f"(0 <= left < right <= {side}, 0 <= top < bottom <= {side}), or [] for all of it"
            )
        others = [task.name for task in self.tasks() if task.simulator != "metaworld"] if self.view_size else []
        if others:
            raise ConfigError(
                f"--view-size: {', '.join(others)} render the whole camera image only (MetaWorld tasks render views)"
            )

    def validate(self) -> None:
        """Check every value before anything is written; raise ConfigError (or TaskError) saying what is accepted."""
        self.tasks()
        if self.samples <= 0:
            raise ConfigError(f"--samples (M) must be a positive integer, got {self.samples}")
        if not self.threshold > 0:
            raise ConfigError(f"--threshold (delta_y) must be > 0 metres, got {self.threshold}")
        if not MIN_IMAGE_SIZE <= self.image_size <= MAX_IMAGE_SIZE:
            raise ConfigError(
                f"--image-size must be between {MIN_IMAGE_SIZE} and {MAX_IMAGE_SIZE} pixels, got {self.image_size}"
            )
        self.check_view()
        if self.camera not in Camera.__args__:
            raise ConfigError(
                f"--camera {self.camera!r} is not a MetaWorld camera; use one of {', '.join(Camera.__args__)}"
            )
        if self.episode_steps < 1:
            raise ConfigError(f"--episode-steps must be >= 1, got {self.episode_steps}")
        if self.image_stats_frames < 1:
            raise ConfigError(f"--image-stats-frames must be >= 1, got {self.image_stats_frames}")
        if self.workers < 0:
            raise ConfigError(f"--workers must be >= 0 (0: one per core), got {self.workers}")
        self.shard_index_and_count()
        self.behaviour.validate()
        self.perturbation.validate("--perturbation")
        if self.view_size and self.perturbation.corrupts_images:
            raise ConfigError(
                f"--perturbation {self.perturbation.describe()}: noise, blur and jpeg corrupt the whole camera image; "
                "collect it (--view-size 0) and let training crop and resize it"
            )
        check_writable(Path(self.output))


def rollout_knobs(config: dict) -> dict[str, object]:
    """The flags and values of a collection config's (``dataclasses.asdict`` of a CollectConfig, or the one a
    dataset recorded) settings that shape its rollouts beyond the dataset's metadata: the episode steps, then
    the behaviour knobs by name; knobs this version does not know are left out."""
    from dataclasses import asdict

    knobs = {} if config.get("episode_steps") is None else {"--episode-steps": config["episode_steps"]}
    known = asdict(BehaviourConfig())
    for name, value in sorted((config.get("behaviour") or {}).items()):
        if name in known:
            knobs[f"--behaviour.{name.replace('_', '-')}"] = value
    return knobs


def parse_shard(text: str) -> tuple[int, int]:
    """``--shard i/N`` as (i, N), or a ConfigError saying what is accepted."""
    try:
        index_text, count_text = text.split("/")
        index, count = int(index_text), int(count_text)
    except ValueError:
        raise ConfigError(f"--shard must look like i/N with integers (e.g. 0/2), got {text!r}") from None
    if count < 1 or not 0 <= index < count:
        raise ConfigError(f"--shard i/N needs N >= 1 and 0 <= i < N, got {text!r}")
    return index, count


def check_writable(folder: Path) -> None:
    """Fail early, with the path, if ``folder`` cannot be created or written."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(f"--output {folder}: {existing} exists and is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ConfigError(f"--output {folder}: {existing} is not writable; choose a folder you can write to")


# The dataset commands (clipft info, repair, merge, push): a folder first, then flags.


@dataclass
class InfoConfig:
    """Summarise a clipft dataset, loaded with plain lerobot.

    Example: clipft info outputs/datasets/window-open
    """

    root: Path | None = None
    """The dataset folder (OUTPUT/<task>); also the first bare argument."""

    required = ("root",)


@dataclass
class RepairConfig:
    """Check a clipft dataset file by file; keep its longest intact run of episodes and rebuild LeRobot's
    metadata from them (then `clipft collect ... --resume` refills it to M).

    Example: clipft repair outputs/datasets/window-open --check
    """

    root: Path | None = None
    """The dataset folder (OUTPUT/<task>); also the first bare argument."""
    check: bool = False
    """Only report what is wrong, change nothing (exit code 1 when something is)."""

    required = ("root",)


@dataclass
class MergeConfig:
    """Merge clipft datasets of one task (from --shard runs or interrupted workers) into one LeRobot dataset.

    Example: clipft merge part0/window-open part1/window-open --output all/window-open
    """

    sources: list[Path] = field(default_factory=list)
    """Finalized clipft datasets of the same task and settings; also the bare arguments."""
    output: Path | None = None
    """Destination folder (must not exist)."""

    required = ("sources", "output")


@dataclass
class PushConfig:
    """Publish a collected dataset to the Hugging Face Hub with LeRobot's push_to_hub.

    Example: clipft push outputs/datasets/window-open --repo-id ORG/clipft-window-open
    """

    root: Path | None = None
    """A finalized clipft dataset folder; also the first bare argument."""
    repo_id: str | None = None
    """Hub dataset id, e.g. ORG/clipft-window-open."""
    private: bool = False
    """Create the repo private."""

    required = ("root", "repo_id")
