"""The scorer of the controller loop: a column of ``clipft eval`` and the scorer of ``clipft run``.

One place builds what drives a trial from a ``ScorerConfig``: the Goal oracle, no signal, an
open_clip model (``ClipScorer``) or a PPO policy from ``clipft baseline ppo``, and the controller
settings of the column (the task's own gains merged in). It sits beside eval and baseline in the
layering: it imports control, train's dataset reader (a column's ``view_reference``) and, for
``kind: ppo``, the baseline's policy loader; eval and robots import it.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field
from typing import Literal

from clipft.control.closed_loop import GoalScorer, NoiseScorer, NullScorer
from clipft.control.controller import ControllerConfig
from clipft.errors import ConfigError
from clipft.models import ModelConfig
from clipft.sim.perturb import PerturbationConfig
from clipft.tasks import TaskSpec

COLUMN_CONTROLLER_FIELDS = ("c", "alpha", "random_sign", "signal_radius", "sign_steps", "probe_one_axis")
"""The controller fields a column can set for itself (``follow`` is applied first, before the task's gains)."""


@dataclass
class ScorerConfig:
    """One column of the tables: the Goal oracle, an open_clip model, or a trained PPO policy."""

    name: str = "Goal"
    """Column title, e.g. Goal, ViT-B/32, tiny (finetune)."""
    kind: Literal["goal", "clip", "none", "noise", "ppo"] = "goal"
    """goal: the paper's Goal oracle (knows the target); clip: an open_clip model scoring images;
    none: no signal at all (the approach term, stuck escape and random moves alone: an ablation);
    noise: Gaussian noise of size ``sigma`` in place of a signal (a model-free control of a signal's size);
    ppo: the paper's PPO baseline, a policy from clipft baseline ppo acting instead of the controller."""
    model: ModelConfig = field(default_factory=ModelConfig)
    """For kind clip: the model (e.g. pretrained: local-dir:outputs/runs/tiny-multitask/export)."""
    sigma: float = 0.0
    """For kind noise: the standard deviation of the noise, one value per trial and step (e.g. 1e-4; a
    tiny model's R1 - R2 on moves of the arm alone is 1e-3 to 1e-2)."""
    policy: str = ""
    """For kind ppo: the saved policy (e.g. outputs/runs/ppo-multitask/policy.zip)."""
    signal_radius: float | None = None
    """This column's controller.signal_radius (m), overriding the suite's (None: the suite's)."""
    follow: bool | None = None
    """This column's controller.follow (clipft's, not the paper's: repeat a gradient move while its own signal
    says it helped), overriding the suite's, with the task's follow gains where it has them (None: the suite's)."""
    random_sign: bool | None = None
    """This column's controller.random_sign (an ablation: the signal's size with a random sign),
    overriding the suite's (None: the suite's)."""
    c: float | None = None
    """This column's random-move size c, overriding the suite's and the task's gains (None: those), so
    one suite can hold a gain study."""
    alpha: float | None = None
    """This column's gradient step alpha, overriding the suite's and the task's gains (None: those)."""
    sign_steps: bool | None = None
    """This column's controller.sign_steps (not the paper's: gradient moves of alpha sign(dV) per axis),
    overriding the suite's and the task's (None: those)."""
    probe_one_axis: bool | None = None
    """This column's controller.probe_one_axis (not the paper's: random moves along one axis, gradient
    moves along the axis probed), overriding the suite's and the task's (None: those)."""
    goal_signal: Literal["per_axis", "scalar"] | None = None
    """For kind goal: the oracle's form, overriding the task's (None: the task's): per_axis (the paper's
    eq.) or scalar (the decrease of the whole squared distance, one number for every input, as a CLIP
    signal is: what a perfect CLIP-like signal reaches with this controller)."""
    tasks: str = ""
    """The suite's tasks this column runs on, a comma list (empty: all of them), e.g. a model trained for
    one twin beside the shared model; its other cells are '-'."""
    deterministic: bool = True
    """For kind ppo: act with the policy's mean (sb3's evaluation default); false samples its Gaussian,
    as in training, from each trial's own generator."""
    perturbation: PerturbationConfig | None = None
    """For kind clip: this column's perturbation of the images, replacing the suite's (None: the suite's), so
    one suite holds a robustness table; a trial draws the same perturbation in every column that has it."""
    view_reference: list[str] = field(default_factory=list)
    """For kind clip: the datasets the model was trained on (one or more per task; empty: off). Each trial's
    first image is then aligned (rotation and translation) to their median image and its colours matched to
    theirs, and every image of the trial gets the same correction: for a bumped camera or another light."""
    smooth: float = 0.0
    """For kind clip: the standard deviation, in pixels of the model's input, of a Gaussian blur of every image
    before the model (0: off), so that fine detail (a render's jagged edges, sensor noise) weighs less against
    the motion."""

    def task_names(self) -> list[str]:
        """The task names of ``tasks`` (empty: every task of the suite)."""
        return [name.strip() for name in self.tasks.split(",") if name.strip()]

    def runs_on(self, task: str) -> bool:
        """Whether this column has trials on ``task``."""
        return not self.tasks or task in self.task_names()

    def models(self) -> list[ModelConfig]:
        """The column's CLIP model, as a list (empty unless kind is clip)."""
        return [self.model] if self.kind == "clip" else []

    def controller_overrides(self) -> dict:
        """The controller fields this column sets (those not None), applied over the suite's and the task's."""
        return {name: getattr(self, name) for name in COLUMN_CONTROLLER_FIELDS if getattr(self, name) is not None}

    def validate(self) -> None:
        """The column's own settings (its model's too); one clear line for a bad value."""
        try:  # the controller's own checks, on the column's overrides
            dataclasses.replace(ControllerConfig(), **self.controller_overrides()).validate()
        except ValueError as error:
            raise ConfigError(f"scorer {self.name!r}: {error}") from error
        if self.kind == "noise" and not self.sigma > 0:
            raise ConfigError(f"scorer {self.name!r}: kind noise needs sigma > 0 (e.g. sigma: 1e-4), got {self.sigma}")
        if self.kind != "noise" and self.sigma:
            raise ConfigError(f"scorer {self.name!r}: sigma is for kind noise columns, not kind {self.kind}")
        if self.goal_signal is not None and self.kind != "goal":
            raise ConfigError(f"scorer {self.name!r}: goal_signal is for kind goal columns, not kind {self.kind}")
        if self.perturbation is not None:
            if self.kind != "clip":
                raise ConfigError(
                    f"scorer {self.name!r}: perturbation is for kind clip columns (kind {self.kind} takes no images); "
                    "the suite's perturbation applies to every column"
                )
            self.perturbation.validate(f"scorer {self.name!r}: perturbation")
        if self.view_reference:
            self._check_view_reference()
        if self.smooth and self.kind != "clip":
            raise ConfigError(f"scorer {self.name!r}: smooth is for kind clip columns, not kind {self.kind}")
        if not 0 <= self.smooth <= 8:
            raise ConfigError(f"scorer {self.name!r}: smooth is a blur in pixels from 0 (off) to 8, got {self.smooth}")
        for model in self.models():
            model.validate()

    def _check_view_reference(self) -> None:
        from pathlib import Path

        from clipft.collect.dataset import CLIPFT_META

        if self.kind != "clip":
            raise ConfigError(f"scorer {self.name!r}: view_reference is for kind clip columns, not kind {self.kind}")
        for source in self.view_reference:  # a Hub id is checked when it loads
            if Path(source).exists() and not (Path(source) / CLIPFT_META).is_file():
                raise ConfigError(
                    f"scorer {self.name!r}: view_reference {source} is not a clipft dataset ({CLIPFT_META} is missing); "
                    "give the datasets the model was trained on"
                )


def load_scorer_models(scorers: list[ScorerConfig], names: set[str] | None = None) -> dict[str, list]:
    """The loaded models (``load_model``) of each CLIP column (of ``names``, if given), by column name:
    a list holding the column's one model. A model that several columns use is loaded once."""
    from clipft.models import load_model

    cache: dict[str, tuple] = {}
    loaded = {}
    for scorer in scorers:
        if scorer.models() and (names is None or scorer.name in names):
            for model in scorer.models():
                if repr(model) not in cache:
                    cache[repr(model)] = load_model(model)
            loaded[scorer.name] = [cache[repr(model)] for model in scorer.models()]
    return loaded


def build_scorer(config: ScorerConfig, task: TaskSpec, loaded: dict):
    """The scorer of one column for one task; ``loaded`` is ``load_scorer_models``' answer. A ppo
    column has no scorer: its policy (``load_column_policy``) acts instead of the controller."""
    if config.kind == "ppo":
        raise ValueError(f"scorer {config.name!r}: a ppo column acts with its policy (load_column_policy)")
    if config.kind in ("goal", "none", "noise"):
        form = config.goal_signal or task.goal_signal
        if config.kind == "goal":
            scorer = GoalScorer(scalar=form == "scalar")
        else:
            scorer = NoiseScorer(config.sigma) if config.kind == "noise" else NullScorer()
        scorer.name = config.name
        return scorer
    from clipft.control.clip_scorer import ClipScorer

    (models,) = loaded[config.name]
    scorer = ClipScorer(config.model, task.t1, task.t2, name=config.name, loaded=models)
    scorer.smooth = config.smooth
    if config.view_reference:  # at the model's input: its size and crop
        scorer.reference = view_reference(
            config.view_reference, task.t1, task.t2, scorer.image_size, scorer.crop, config.smooth
        )
    return scorer


def view_reference(sources: list[str], t1: str, t2: str, image_size: int, crop: list[int] | None, smooth: float = 0.0):
    """The training view (``ViewReference``) of the task with texts (t1, t2) among the datasets ``sources``,
    at a model's input size and crop, its frames smoothed as the column's images are; computed once per
    process."""
    references = _view_references(tuple(sources), image_size, tuple(crop or ()), smooth)
    if (t1, t2) not in references:
        found = "; ".join(f"{a!r} / {b!r}" for a, b in references) or "none"
        raise ConfigError(f"view_reference: no dataset of the task {t1!r} / {t2!r} among {sources} (found: {found})")
    return references[(t1, t2)]


@functools.lru_cache(maxsize=16)
def _view_references(sources: tuple[str, ...], image_size: int, crop: tuple[int, ...], smooth: float) -> dict:
    from clipft.control.view_calibration import ViewReference
    from clipft.train.data import load_task_frames

    return {
        (frames.t1, frames.t2): ViewReference.of_frames(frames.images, smooth)
        for frames in load_task_frames(list(sources), image_size, crop=list(crop) or None)
    }


def load_column_policy(config: ScorerConfig):
    """The PPO policy of a ``kind: ppo`` column (``clipft baseline ppo``'s policy.zip)."""
    from clipft.baseline.policy import load_policy

    return load_policy(config.policy)


def check_column_policies(scorers: list[ScorerConfig], task_names: list[str], substeps: int) -> None:
    """Every ppo column's policy loads and was trained on these tasks at this control step (checked
    before any trial)."""
    if any(scorer.kind == "ppo" for scorer in scorers):
        from clipft.baseline.policy import check_policy

        for scorer in scorers:
            if scorer.kind == "ppo":
                check_policy(scorer.policy, [name for name in task_names if scorer.runs_on(name)], substeps)


def column_controller(controller: ControllerConfig, scorer: ScorerConfig, task: TaskSpec | None = None):
    """``controller`` (a suite's or a run's) with the column's ``follow``, then the task's own gains where
    it left a field at its default (e.g. c = 0.02 for box-rearrangement; with follow, the task's follow
    gains), then the column's ``c``, ``alpha``, ``random_sign``, ``signal_radius``, ``sign_steps`` and
    ``probe_one_axis``."""
    if scorer.follow is not None:
        controller = dataclasses.replace(controller, follow=scorer.follow)
    if task is not None and task.controller_defaults:
        defaults = ControllerConfig()
        kept = {
            name: value
            for name, value in task.controller_overrides(follow=controller.follow).items()
            if getattr(controller, name) == getattr(defaults, name)
        }
        controller = dataclasses.replace(controller, **kept)
    overrides = scorer.controller_overrides()
    return dataclasses.replace(controller, **overrides) if overrides else controller
