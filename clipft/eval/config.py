"""Typed configuration of ``clipft eval`` (draccus: suite keys and flags are these fields)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from clipft.collect.config import Camera, ConfigError
from clipft.control.controller import ControllerConfig
from clipft.models import ModelConfig
from clipft.tasks import resolve_tasks


@dataclass
class ScorerConfig:
    """One column of the tables: the Goal oracle or an open_clip model."""

    name: str = "Goal"
    """Column title, e.g. Goal, ViT-B/32, tiny (finetune)."""
    kind: Literal["goal", "clip", "none"] = "goal"
    """goal: the paper's Goal oracle (knows the target); clip: an open_clip model scoring images;
    none: no signal at all (the approach term, stuck escape and random moves alone: an ablation)."""
    model: ModelConfig = field(default_factory=ModelConfig)
    """For kind clip: the model (e.g. pretrained: local-dir:outputs/runs/tiny-multitask/export)."""


@dataclass
class EvalConfig:
    """Closed-loop success (paper Table 4) and text accuracy (Table 5) for several scorers.

    Example: clipft eval eval/paper-sim.yaml --trials=10
    """

    tasks: str = "all"
    """Tasks: a short name, a comma list, or 'all' (the paper's six)."""
    trials: int = 100
    """Trials per task and scorer; trial k uses variation k mod 50 of MT1(seed + floor(k / 50))."""
    steps: int = 0
    """Control steps per trial; 0: the task's episode length (1,000; 500 for windows)."""
    seed: int = 0
    """Base MT1 seed of the trial variations (collection defaults to 1000, so they are held out)."""
    lockstep: int = 10
    """Trials run in lockstep, their images scored in one batched forward per step."""
    camera: Camera = "corner4"
    """Camera of the CLIP scorers' images (use the training data's)."""
    image_size: int = 224
    """Rendered image side (use the training data's)."""
    scorers: list[ScorerConfig] = field(default_factory=lambda: [ScorerConfig()])
    """Columns of the tables."""
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    """Randomized-controller gains and switches."""
    text_accuracy_datasets: list[str] = field(default_factory=list)
    """Held-out clipft datasets for Table 5 (text accuracy A of each CLIP scorer)."""
    text_accuracy_pairs: int = 2000
    """Random image pairs per task for A (paper: 2,000)."""
    output: str = "outputs/eval/run"
    """Run folder: results.json, table.md, CSV, episodes.jsonl, config.yaml, plots."""
    resume: bool = False
    """Keep finished trials of an interrupted run in ``output`` and run the rest."""
    workers: int = 1
    """Processes running trials in parallel (lockstep batches are dealt out to them)."""
    shard: str = "0/1"
    """Run only trials k with k mod N == i (i/N), e.g. one shard per machine; join the shards' output
    folders with clipft merge-eval."""
    threads: int = 0
    """torch intra-op threads of the CLIP scorers (0: torch's default; each --workers process uses 1).
    On a machine shared with other jobs, 1 avoids oversubscribed cores."""
    gif: bool = False
    """Also save a GIF of trial 0 of every task and scorer (gif_<task>_<scorer>.gif)."""
    gif_every: int = 5
    """Control steps between GIF frames."""

    def validate(self) -> None:
        resolve_tasks(self.tasks)
        if self.trials < 1 or self.lockstep < 1 or self.steps < 0 or self.text_accuracy_pairs < 1:
            raise ConfigError("trials, lockstep and text_accuracy_pairs must be >= 1 and steps >= 0")
        if not self.scorers:
            raise ConfigError("scorers is empty: give at least one (kind: goal or clip)")
        names = [scorer.name for scorer in self.scorers]
        if len(set(names)) != len(names):
            raise ConfigError(f"scorer names must be unique, got {names}")
        for scorer in self.scorers:
            if scorer.kind == "clip":
                scorer.model.validate()
        if self.threads < 0:
            raise ConfigError(f"threads must be >= 0, got {self.threads}")
        if self.workers < 1 or self.gif_every < 1:
            raise ConfigError(f"workers and gif_every must be >= 1, got {self.workers} and {self.gif_every}")
        self.shard_index_and_count()
        self.controller.validate()

    def shard_index_and_count(self) -> tuple[int, int]:
        try:
            index_text, count_text = self.shard.split("/")
            index, count = int(index_text), int(count_text)
        except ValueError:
            raise ConfigError(f"--shard must look like i/N with integers (e.g. 0/2), got {self.shard!r}") from None
        if count < 1 or not 0 <= index < count:
            raise ConfigError(f"--shard i/N needs N >= 1 and 0 <= i < N, got {self.shard!r}")
        return index, count

    def shard_trials(self) -> list[int]:
        """The trial numbers this shard runs."""
        index, count = self.shard_index_and_count()
        return [trial for trial in range(self.trials) if trial % count == index]
