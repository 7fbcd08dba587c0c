"""Typed configuration of ``clipft train`` (draccus: recipe keys and flags are these fields)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from clipft.errors import ConfigError
from clipft.models import ModelConfig


@dataclass
class DataConfig:
    """Where the frames come from and how pairs are drawn from them (paper Algorithm 1, second half)."""

    datasets: list[str] = field(default_factory=list)
    """clipft datasets: local folders (OUTPUT/<task>) or Hub dataset ids; each carries its task's T1/T2."""
    tasks: list[str] = field(default_factory=list)
    """Train on these tasks only (short names); empty: every task found in the datasets."""
    validation_fraction: float = 0.1
    """Fraction of each task's episodes held out for validation (split by episode, never by frame)."""
    pair_margin: float = 0.0
    """Exclude pairs with |y2 - y1| below this (m); the paper uses none (0)."""
    out_of_view_label: bool = False
    """Not the paper's: the frames of a rearrangement twin whose object centre lies outside the model's
    view of the camera image all get the task's lowest y. A chair driven out of view leaves images that
    look alike whatever its distance, so their different labels are noise; one label makes their pairs
    ties (left out: it needs pair_margin > 0) and keeps every frame in view above them."""
    in_batch_negatives: bool = False
    """Also contrast each feature difference with the texts of every task in the batch (not the paper's loss)."""
    validation_pairs: int = 2000
    """Random validation image pairs per task for the text accuracy A (paper: 2,000)."""
    frame_stride: int = 1
    """Keep every k-th stored frame of the datasets (1: all). Saves memory at large image sizes;
    every episode (variation) stays."""
    group_size: int = 0
    """Train on frame groups instead of independent pairs (not the paper's sampling): a step still
    encodes 2 x pairs_per_step frames, drawn as groups of this many distinct frames of one task,
    and takes the paper's per-pair loss on all k(k-1)/2 pairs inside each group, so one forward
    of the image encoder serves many more pairs. 0: the paper's independent pairs."""
    move_datasets: list[str] = field(default_factory=list)
    """Move datasets (``clipft collect-moves``: every control step of closed-loop trials) of the tasks
    trained on; their moves feed ``tie_pairs`` and ``move_pairs`` (not the paper's data)."""
    tie_pairs: int = 0
    """Moves of the arm alone (the object still) per step whose R1 - R2 is driven to 0 by the tie
    term (not the paper's): the paper's controller divides R1 - R2 by a move of a few mm, so a
    signal on such moves swamps its approach term. 0: off."""
    tie_weight: float = 100.0
    """w of the tie term: loss + w * mean((R1 - R2)^2) over the tie pairs."""
    move_pairs: int = 0
    """Moves that changed the distance (consecutive control steps), per step, added to the paper's
    per-pair loss beside its random pairs (not the paper's). 0: off."""
    move_gain: float = 0.0
    """Graded move pairs (not the paper's): > 0 takes the move pairs out of the paper's loss and
    drives each one's R1 - R2 to move_gain x its true change of -distance (m) with the tie term
    (weight ``tie_weight``). The paper's controller divides R1 - R2 by the move, so a signal in
    proportion to the change estimates the gradient, and a move the model cannot read costs least
    at 0. 0: move pairs take the paper's loss."""
    validation_moves: list[str] = field(default_factory=list)
    """Held-out move datasets: the move signal measure (``clipft.train.moves``) is logged beside A at
    every evaluation, so a checkpoint or recipe can be chosen by it."""
    augment_shift: int = 0
    """Training augmentation (not the paper's): shift both images of a pair by the same random
    offset of up to this many pixels per axis (edge pixels repeat); 0 turns it off. The camera
    is fixed during control, so one offset per pair keeps the pair's difference a pure motion."""
    augment_brightness: float = 0.0
    """Training augmentation (not the paper's): scale both images of a pair by the same random
    factor in [1 - b, 1 + b]; 0 turns it off."""

    def validate(self) -> None:
        if not self.datasets:
            raise ConfigError("data.datasets is empty: give one or more clipft datasets (folders or Hub ids)")
        if not 0 <= self.validation_fraction < 1:
            raise ConfigError(f"data.validation_fraction must be in [0, 1), got {self.validation_fraction}")
        if self.pair_margin < 0:
            raise ConfigError(f"data.pair_margin must be >= 0, got {self.pair_margin}")
        if self.out_of_view_label and self.pair_margin <= 0:
            raise ConfigError(
                "data.out_of_view_label gives the frames out of view one label: set data.pair_margin > 0 "
                "(e.g. 0.001) so that their ties are left out of the pairs"
            )
        if self.validation_pairs < 1:
            raise ConfigError(f"data.validation_pairs must be >= 1, got {self.validation_pairs}")
        if self.frame_stride < 1:
            raise ConfigError(f"data.frame_stride must be >= 1, got {self.frame_stride}")
        if self.group_size == 1 or self.group_size < 0:
            raise ConfigError(f"data.group_size must be 0 (off) or >= 2 frames, got {self.group_size}")
        if self.tie_pairs < 0 or self.move_pairs < 0 or self.tie_weight < 0:
            raise ConfigError(
                f"data.tie_pairs, data.move_pairs and data.tie_weight must be >= 0, got "
                f"{self.tie_pairs}, {self.move_pairs}, {self.tie_weight}"
            )
        if self.move_gain < 0 or (self.move_gain and not self.move_pairs):
            raise ConfigError(
                f"data.move_gain grades the move pairs: it must be 0 (off) or > 0 with data.move_pairs > 0, "
                f"got move_gain={self.move_gain}, move_pairs={self.move_pairs}"
            )
        if (self.tie_pairs or self.move_pairs) and not self.move_datasets:
            raise ConfigError(
                "data.tie_pairs and data.move_pairs draw controller moves: give data.move_datasets "
                "(record them with `clipft collect-moves`)"
            )
        if self.augment_shift < 0:
            raise ConfigError(f"data.augment_shift must be >= 0 pixels, got {self.augment_shift}")
        if not 0 <= self.augment_brightness < 1:
            raise ConfigError(f"data.augment_brightness must be in [0, 1), got {self.augment_brightness}")


@dataclass
class TrainConfig:
    """Contrastive fine-tune of an open_clip model on feature-difference/text pairs.

    Example: clipft train recipes/tiny-multitask.yaml --steps=2000
    """

    output: str = "outputs/runs/run"
    """Run folder: config.yaml, metrics, checkpoints/ and export/."""
    model: ModelConfig = field(default_factory=ModelConfig)
    """The open_clip model and its initialisation."""
    data: DataConfig = field(default_factory=DataConfig)
    """Datasets, split and pair sampling."""
    steps: int = 1000
    """Optimizer steps."""
    pairs_per_step: int = 64
    """Image pairs per optimizer step (across all processes and accumulation micro-steps)."""
    gradient_accumulation: int = 1
    """Micro-steps per optimizer step (pairs_per_step must divide by it times the process count)."""
    learning_rate: float = 5e-4
    """Peak AdamW learning rate."""
    weight_decay: float = 0.1
    """AdamW weight decay (not applied to biases, norms, embeddings and the logit scale)."""
    warmup_steps: int = 50
    """Linear warm-up steps before the cosine decay."""
    seed: int = 0
    """Seed of the initialisation, the split and the pair sampler."""
    mixed_precision: Literal["no", "bf16", "fp16"] = "no"
    """accelerate mixed precision."""
    cpu: bool = False
    """Train on the CPU even where an accelerator is available."""
    threads: int = 0
    """torch intra-op threads on the CPU (0: torch's default)."""
    eval_every: int = 200
    """Steps between held-out text-accuracy evaluations (also at the end)."""
    checkpoint_every: int = 500
    """Steps between checkpoints (also at the end and on Ctrl-C)."""
    keep_checkpoints: int = 2
    """Most recent checkpoints kept."""
    resume: bool = False
    """Continue the run in ``output`` from its latest checkpoint (model, optimizer, scheduler, RNG, sampler)."""
    log_every: int = 10
    """Steps between metric rows."""
    tensorboard: bool = False
    """Also log to tensorboard (needs the tensorboard package)."""
    wise_ft: float = 1.0
    """Not the paper's: the export's weights are (1 - wise_ft) x the initial model's + wise_ft x the trained
    ones (WiSE-FT, weight-space ensembling), and its A is measured on them; 1: the trained weights. It keeps
    a fine-tune's closed-loop signal and much of its initial model's A (docs/train.md). Needs model.pretrained."""
    signal_scale: float = 1.0
    """Not the paper's: the export's text features get a common offset (in the text tower's final LayerNorm
    bias, so plain open_clip loads it) that makes every training task's R1 - R2 about signal_scale x the
    trained model's, its sign kept (``clipft.train.signal_scale``). The paper's controller adds R1 - R2 over a
    move of a few mm to its approach term: a fine-tune's signal can drown that term (docs/train.md). 1: off."""

    def validate(self) -> None:
        self.model.validate()
        self.data.validate()
        if not 0 < self.wise_ft <= 1:
            raise ConfigError(f"wise_ft must be in (0, 1] (1: the trained weights), got {self.wise_ft}")
        if not 0 < self.signal_scale <= 1:
            raise ConfigError(f"signal_scale must be in (0, 1] (1: off), got {self.signal_scale}")
        if self.wise_ft < 1 and not self.model.pretrained:
            raise ConfigError(
                "wise_ft < 1 mixes the trained weights with the initial model's: give model.pretrained "
                "(e.g. local-dir:outputs/runs/tiny-multitask-view/export), not a random initialisation"
            )
        for name in (
            "steps",
            "pairs_per_step",
            "gradient_accumulation",
            "eval_every",
            "checkpoint_every",
            "keep_checkpoints",
            "log_every",
        ):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.pairs_per_step % self.gradient_accumulation:
            raise ConfigError(
                f"pairs_per_step ({self.pairs_per_step}) must be divisible by gradient_accumulation ({self.gradient_accumulation})"
            )
        frames = 2 * self.pairs_per_step // self.gradient_accumulation
        if self.data.group_size and frames % self.data.group_size:
            raise ConfigError(
                f"data.group_size ({self.data.group_size}) must divide the {frames} frames a micro-step encodes "
                f"(2 x pairs_per_step / gradient_accumulation)"
            )
        if self.learning_rate <= 0:
            raise ConfigError(f"learning_rate must be > 0, got {self.learning_rate}")
        if self.tensorboard:
            import importlib.util

            if importlib.util.find_spec("tensorboard") is None:
                raise ConfigError("tensorboard: true needs the tensorboard package (pip install tensorboard)")
        if self.warmup_steps < 0:
            raise ConfigError(f"warmup_steps must be >= 0, got {self.warmup_steps}")


@dataclass
class PublishConfig:
    """Upload a run's exported model (open_clip Hub folder and model card) with huggingface_hub.

    Example: clipft publish outputs/runs/tiny --repo-id ORG/clipft-tiny --dry-run
    """

    run: Path | None = None
    """A finished run folder (or its export/ folder); also the first bare argument."""
    repo_id: str | None = None
    """Hub model id, e.g. ORG/clipft-tiny."""
    dry_run: bool = False
    """List what would be uploaded, upload nothing."""
    private: bool = False
    """Create the repo private."""

    required = ("run", "repo_id")
