"""Typed configuration of ``clipft score`` (draccus: YAML keys and flags are these fields)."""

from __future__ import annotations

from dataclasses import dataclass, field

from clipft.errors import ConfigError
from clipft.models import ModelConfig


@dataclass
class ScoreConfig:
    """Score a dataset, a video or a folder of frames with a clipft model: per-frame signal R1 - R2 and progress.

    Example: clipft score outputs/demo/heldout/drawer-open --model.pretrained=local-dir:outputs/demo/run/export
    """

    source: str = ""
    """What to score: a LeRobot dataset folder or Hub id ORG/NAME, a video file, or a folder of frames (sorted by name)."""
    model: ModelConfig = field(default_factory=ModelConfig)
    """The model (e.g. --model.architecture=clipft-tiny-p16-112 --model.pretrained=local-dir:RUN/export)."""
    task: str = ""
    """A task of clipft's table whose T1/T2 to use (e.g. drawer-open); empty: --t1/--t2 or the dataset's own texts."""
    t1: str = ""
    """The instruction text T1 (progress rises while it is being done); with --t2, overrides --task and the dataset's."""
    t2: str = ""
    """The opposite text T2."""
    image_key: str = ""
    """The dataset's image feature to score (meta/info.json); empty: its only one."""
    output: str = "outputs/score"
    """Folder for scores.csv, summary.json and progress_<episode>.png (new or empty; written only on success)."""
    episodes: int = 0
    """Score at most this many episodes (in episode order); 0: all."""
    plots: int = 4
    """Write progress_<episode>.png for this many first episodes."""
    batch_size: int = 64
    """Images per model forward."""
    device: str = "cpu"
    """torch device of the model (cpu, cuda, ...)."""
    threads: int = 1
    """torch intra-op threads (1: the machine is shared)."""

    def validate(self) -> None:
        if not self.source:
            raise ConfigError(
                "no source: clipft score SOURCE (a LeRobot dataset folder or Hub id, a video file or a folder of frames)"
            )
        if bool(self.t1.strip()) != bool(self.t2.strip()):
            raise ConfigError("give both --t1 and --t2 (the instruction and its opposite), or neither")
        if self.t1.strip() and self.t1.strip() == self.t2.strip():
            raise ConfigError(f"--t1 and --t2 must differ (got {self.t1!r} twice)")
        if self.task:
            from clipft.errors import TaskError
            from clipft.tasks import TASKS

            if self.task not in TASKS:
                raise TaskError(f"unknown task {self.task!r}; tasks with texts: {', '.join(TASKS)} (or give --t1/--t2)")
        for name in ("episodes", "plots"):
            if getattr(self, name) < 0:
                raise ConfigError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("batch_size", "threads"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        self.model.validate()
