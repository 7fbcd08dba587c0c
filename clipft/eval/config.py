"""Typed configuration of ``clipft eval`` (draccus: suite keys and flags are these fields)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from clipft.collect.config import Camera, parse_shard
from clipft.control.controller import ControllerConfig
from clipft.errors import ConfigError
from clipft.scorers import ScorerConfig
from clipft.sim.perturb import PerturbationConfig
from clipft.tasks import resolve_tasks


@dataclass
class EvalConfig:
    """Closed-loop success (paper Table 4) and text accuracy (Table 5) for several scorers.

    Example: clipft eval eval/paper-sim.yaml --trials=10
    """

    tasks: str = "all"
    """Tasks: a short name, a comma list, or 'all' (the paper's six)."""
    trials: int = 100
    """Trials per task and scorer; trial k uses variation k mod 50 of MT1(seed + floor(k / 50)). A task with an
    evaluation protocol (the rearrangement twins: 5 initial positions x 6 trials) repeats it: trial k is
    trial k mod 30 of seed + floor(k / 30), its initial position and random moves, so 150 trials are the
    protocol on the initial positions of seeds seed .. seed + 4 (table.md gives each one)."""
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
    fast_render: bool = False
    """Render each CLIP column's images as its model sees them, its crop straight at its input size
    with simplified meshes (``clipft.control.sim_world.model_view``: about 1.6x the control steps
    of the tiny model; MetaWorld tasks). Off: the whole ``image_size`` camera image, cropped and
    resized, as the training data was made (the reference path). A column whose perturbation
    corrupts images (noise, blur, jpeg) takes the reference path: they act on the whole camera image."""
    perturbation: PerturbationConfig = field(default_factory=PerturbationConfig)
    """What the camera sees, perturbed per trial (camera pose, light, colours, distractors, noise, blur,
    jpeg; off, low, middle or high), seeded by seed, task and trial: every column of a trial sees the same.
    A clip column's own perturbation replaces it. All off: the images as they are."""
    stop_at_success: bool = False
    """Retire each trial at its first success (no more physics, rendering or encoding for it) and end
    a lockstep batch once all have succeeded (clipft's, for speed: the any-step figures and
    first-success steps are unchanged, the signal agreement counts moves up to each trial's first
    success, the last-step figures are not measured). Off: every trial runs its whole episode."""
    substeps: int = 8
    """MetaWorld steps per control step, the command held over them. A MetaWorld step is 12.5 ms
    (frame_skip 5 x 2.5 ms); 8 gives the paper's 0.1 s control step (section 4.2), which also makes
    the controller's 10-step stuck window the paper's "last 1.0 s". 1: one MetaWorld step per
    control step (door-open Goal success 0.00-0.15 there)."""
    text_accuracy_datasets: list[str] = field(default_factory=list)
    """Held-out clipft datasets for Table 5 (text accuracy A of each CLIP scorer)."""
    text_accuracy_pairs: int = 2000
    """Random image pairs per task for A (paper: 2,000)."""
    move_datasets: list[str] = field(default_factory=list)
    """Held-out move datasets (``clipft collect-moves``, on seeds apart from the trials'): the signal of
    every CLIP column scored on the controller's own moves, beside A (the no-signal column as reference)."""
    output: str = "outputs/eval/run"
    """Run folder: results.json, table.md, CSV, episodes.jsonl, config.yaml, plots."""
    resume: bool = False
    """Keep finished trials of an interrupted run in ``output`` and run the rest."""
    workers: int = 0
    """Processes running trials in parallel (lockstep batches are dealt out to them, one torch thread
    each). 0: one per available core, at most one per lockstep batch still to run (one for one batch)."""
    shard: str = "0/1"
    """Run only trials k with k mod N == i (i/N), e.g. one shard per machine; join the shards' output
    folders with clipft merge-eval."""
    threads: int = 0
    """torch intra-op threads of the CLIP scorers (0: torch's default; with more than one worker, each uses 1).
    On a machine shared with other jobs, 1 avoids oversubscribed cores."""
    record_in_model_card: bool = True
    """Add the tables to the model card of every clipft export scored (export/evaluations/)."""
    gif: bool = False
    """Also save a GIF of trial 0 of every task and scorer (gif_<task>_<scorer>.gif)."""
    gif_every: int = 5
    """Control steps between GIF frames."""

    def validate(self) -> None:
        tasks = resolve_tasks(self.tasks)
        if self.trials < 1 or self.lockstep < 1 or self.steps < 0 or self.text_accuracy_pairs < 1:
            raise ConfigError("trials, lockstep and text_accuracy_pairs must be >= 1 and steps >= 0")
        if self.substeps < 1:
            raise ConfigError(f"substeps must be >= 1, got {self.substeps}")
        if not self.scorers:
            raise ConfigError("scorers is empty: give at least one (kind: goal or clip)")
        names = [scorer.name for scorer in self.scorers]
        if len(set(names)) != len(names):
            raise ConfigError(f"scorer names must be unique, got {names}")
        for scorer in self.scorers:
            scorer.validate()
            unknown = [name for name in scorer.task_names() if name not in {task.name for task in tasks}]
            if unknown or (scorer.tasks and not scorer.task_names()):
                raise ConfigError(
                    f"scorer {scorer.name!r}: tasks {scorer.tasks!r} names tasks the suite does not run "
                    f"({', '.join(unknown) or 'none'}); give some of: {', '.join(task.name for task in tasks)}"
                )
            others = [task.name for task in tasks if task.simulator != "metaworld"]
            if scorer.kind == "ppo" and others:
                raise ConfigError(
                    f"scorer {scorer.name!r}: the PPO baseline acts in MetaWorld tasks only, not {', '.join(others)}"
                )
            if scorer.kind == "ppo" and not Path(scorer.policy).is_file():
                raise ConfigError(
                    f"scorer {scorer.name!r}: policy {scorer.policy!r} is not a file; give the policy.zip "
                    "of a clipft baseline ppo run (scorers: [{name: PPO, kind: ppo, policy: RUN/policy.zip}])"
                )
        if self.threads < 0:
            raise ConfigError(f"threads must be >= 0, got {self.threads}")
        if self.workers < 0:
            raise ConfigError(f"workers must be >= 0 (0: one per core), got {self.workers}")
        if self.gif_every < 1:
            raise ConfigError(f"gif_every must be >= 1, got {self.gif_every}")
        self.perturbation.validate()
        self.shard_index_and_count()
        self.controller.validate()

    def shard_index_and_count(self) -> tuple[int, int]:
        return parse_shard(self.shard)

    def column_perturbation(self, scorer: ScorerConfig) -> PerturbationConfig:
        """The perturbation a column's trials get: its own, else the suite's."""
        return scorer.perturbation if scorer.perturbation is not None else self.perturbation

    def perturbs_images(self, scorer: ScorerConfig) -> bool:
        """Whether a column scores perturbed images (a clip column under an active perturbation): its
        held-out A and move measure, taken on clean renders, would not be its own."""
        return scorer.kind == "clip" and self.column_perturbation(scorer).active

    def reference_path_columns(self) -> list[str]:
        """The CLIP columns that ``fast_render`` leaves on the reference path: their perturbation
        corrupts the images, which a real camera does to the whole camera image."""
        if not self.fast_render:
            return []
        return [
            scorer.name
            for scorer in self.scorers
            if scorer.kind == "clip" and self.column_perturbation(scorer).corrupts_images
        ]

    def cells(self, tasks) -> int:
        """The (task, column) cells with trials: each column on the tasks it runs on."""
        return sum(scorer.runs_on(task.name) for task in tasks for scorer in self.scorers)

    def shard_trials(self) -> list[int]:
        """The trial numbers this shard runs."""
        index, count = self.shard_index_and_count()
        return [trial for trial in range(self.trials) if trial % count == index]


@dataclass
class MergeEvalConfig:
    """Join the output folders of `clipft eval --shard i/N` runs of one suite into one evaluation.

    Example: clipft merge-eval eval-0 eval-1 --output outputs/eval/paper-sim
    """

    shards: list[Path] = field(default_factory=list)
    """The shards' eval output folders; also the bare arguments."""
    output: Path | None = None
    """Destination folder (new or empty)."""

    required = ("shards", "output")
