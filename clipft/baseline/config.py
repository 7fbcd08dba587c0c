"""Typed configuration of ``clipft baseline ppo`` (draccus: recipe keys and flags are these fields)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from clipft.collect.config import Camera
from clipft.errors import ConfigError
from clipft.models import ModelConfig
from clipft.tasks import resolve_tasks


@dataclass
class PPOConfig:
    """The paper's PPO baseline (section 4.2, Table 2): one policy for the six MetaWorld tasks.

    Example: clipft baseline ppo recipes/baselines/ppo-multitask.yaml
    """

    output: str = "outputs/runs/ppo-multitask"
    """Run folder: config.yaml, metrics.jsonl/csv, checkpoints/ and policy.zip (stable-baselines3's format)."""
    tasks: str = "all"
    """Tasks the one policy learns: a comma list of short names or 'all' (the paper's six). The
    task id input is i/N with i the task's 1-based place in this list."""
    episodes: int = 3000
    """Training episodes over all tasks (Table 2: 3,000)."""
    episode_steps: int = 500
    """Control steps of a training episode (MetaWorld's max_path_length; the paper's 1.5e6 images
    over 3,000 episodes are 500 steps each)."""
    substeps: int = 8
    """MetaWorld steps per control step, the action held over them and their rewards summed: 8 gives
    the paper's 0.1 s control step (a MetaWorld step is 12.5 ms), as clipft eval's substeps. The
    policy is evaluated with the substeps it was trained with."""
    envs: int = 4
    """Environments stepped in this process (stable-baselines3 DummyVecEnv); env k runs the tasks
    in turn, starting with task k."""
    update_steps: int = 2000
    """Environment steps (all envs together) per PPO update: the minimal PPO code's
    update_timestep = 4 x max_ep_len. Must be a multiple of envs."""
    epochs: int = 80
    """Optimisation epochs over each update's data (K_epochs = 80 of the minimal PPO code: our
    reading of Table 2's 'number of episodes for update: 80')."""
    batch_size: int = 0
    """Minibatch size of an epoch; 0: the whole update in one batch (as the minimal PPO code)."""
    gamma: float = 0.99
    """Discount factor (Table 2)."""
    gae_lambda: float = 1.0
    """GAE lambda; 1.0 gives the Monte Carlo returns of the minimal PPO code."""
    clip_range: float = 0.2
    """PPO clipping parameter (Table 2)."""
    actor_learning_rate: float = 1e-3
    """Adam learning rate of the actor network and the action log-std (Table 2)."""
    critic_learning_rate: float = 3e-4
    """Adam learning rate of the critic network (Table 2)."""
    entropy_coef: float = 0.01
    """Entropy bonus coefficient (the minimal PPO code's 0.01)."""
    value_coef: float = 0.5
    """Value-loss coefficient (the minimal PPO code's 0.5)."""
    normalize_reward: bool = True
    """Scale rewards by a running standard deviation of the discounted return (stable-baselines3's
    VecNormalize, rewards only): stands in for the minimal PPO code's normalisation of the returns
    of each update, which stable-baselines3 does not have. Observations are not normalised."""
    max_grad_norm: float = 0.0
    """Gradient-norm clip; 0: none (the minimal PPO code has none; stable-baselines3 defaults to 0.5)."""
    action_std: float = 0.6
    """Initial standard deviation of the Gaussian actions (the minimal PPO code's action_std_init);
    learned from there on (stable-baselines3's state-independent log-std)."""
    hidden: int = 128
    """Units of each of the two hidden layers of the actor and of the critic (paper: 128)."""
    seed: int = 1000
    """MT1 seed of the training variations (variation e mod 50 of MT1(task, seed)) and of torch;
    evaluation starts at MT1 seed 0, so training variations are held out from it."""
    threads: int = 1
    """torch intra-op threads (1: the networks are small and the machine is shared)."""
    checkpoint_every: int = 200
    """Episodes between checkpoints (also at the end and on Ctrl-C)."""
    keep_checkpoints: int = 2
    """Most recent checkpoints kept."""
    resume: bool = False
    """Continue the run in output from its latest checkpoint (model, optimizer, step and episode counts)."""
    reward: Literal["metaworld", "sparse", "clip", "clip_progress", "noise", "none"] = "metaworld"
    """The reward PPO learns from: metaworld (MetaWorld's shaped reward), sparse (1 on a step that ends
    in success by the task's rule, else 0), clip (a clipft model's R1 - R2 of the frames rendered before
    and after each control step, against the running task's T1/T2: clipft.score.reward.ClipReward),
    clip_progress (potential-based shaping on the model's progress since the episode's first frame),
    noise (Gaussian noise of noise_sigma a step: the model-free control of a clip reward) or none
    (nothing: with reach_weight, the reach term alone)."""
    reach_weight: float = 0.0
    """Weight of a reach term added to the reward: potential-based shaping on minus the hand-to-object
    distance in metres (the approach the paper's controller is given), gamma d[t] - d[t+1] a step
    times this weight. 0: none."""
    noise_sigma: float = 0.0
    """For reward noise: the standard deviation of its reward a step (size it to a clip run's
    metrics.jsonl model_reward_std)."""
    reward_model: ModelConfig = field(default_factory=lambda: ModelConfig(architecture="clipft-tiny-p16-112"))
    """For the clip rewards: the model (e.g. --reward-model.pretrained=local-dir:outputs/demo/run/export)."""
    reward_camera: Camera = "corner4"
    """For the clip rewards: the MetaWorld camera rendered each step (the one the model's data was collected with)."""
    reward_image_size: int = 224
    """For the clip rewards: the rendered frame's size in pixels (the collected data's; the model resizes it)."""

    def validate(self) -> None:
        others = [task.name for task in resolve_tasks(self.tasks) if task.simulator != "metaworld"]
        if others:
            raise ConfigError(f"tasks: the PPO baseline trains on MetaWorld tasks only, not {', '.join(others)}")
        for name in (
            "episodes",
            "episode_steps",
            "substeps",
            "envs",
            "update_steps",
            "epochs",
            "checkpoint_every",
            "threads",
        ):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.keep_checkpoints < 1:
            raise ConfigError(f"keep_checkpoints must be >= 1, got {self.keep_checkpoints}")
        if self.update_steps % self.envs:
            raise ConfigError(f"update_steps ({self.update_steps}) must be a multiple of envs ({self.envs})")
        if self.batch_size < 0 or self.batch_size == 1 or self.batch_size > self.update_steps:
            raise ConfigError(
                f"batch_size must be 0 (the whole update) or in [2, update_steps={self.update_steps}], got {self.batch_size}"
            )
        for name in ("gamma", "gae_lambda"):
            if not 0 < getattr(self, name) <= 1:
                raise ConfigError(f"{name} must be in (0, 1], got {getattr(self, name)}")
        for name in ("clip_range", "actor_learning_rate", "critic_learning_rate", "action_std"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("entropy_coef", "value_coef", "max_grad_norm"):
            if getattr(self, name) < 0:
                raise ConfigError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.hidden < 1:
            raise ConfigError(f"hidden must be >= 1, got {self.hidden}")
        if self.reach_weight < 0:
            raise ConfigError(f"reach_weight must be >= 0, got {self.reach_weight}")
        if self.reward == "none" and self.reach_weight == 0:
            raise ConfigError("reward none with reach_weight 0 gives PPO nothing to learn: set --reach-weight > 0")
        if (self.reward == "noise") != (self.noise_sigma > 0) or self.noise_sigma < 0:
            raise ConfigError(
                f"noise_sigma must be > 0 with reward noise and 0 otherwise, got {self.noise_sigma} with reward {self.reward}"
            )
        if self.uses_model:
            model = self.reward_model
            if not model.pretrained and not model.architecture.startswith(("local-dir:", "hf-hub:")):
                raise ConfigError(
                    f"reward {self.reward} needs trained weights: --reward-model.pretrained=local-dir:RUN/export "
                    "(or a checkpoint file); a randomly initialised model's signal is noise"
                )
            model.validate()
            if not 32 <= self.reward_image_size <= 1024:
                raise ConfigError(f"reward_image_size must be between 32 and 1024 pixels, got {self.reward_image_size}")

    @property
    def uses_model(self) -> bool:
        """Whether the reward is a clipft model's (clip, clip_progress): frames rendered and encoded each step."""
        return self.reward in ("clip", "clip_progress")

    @property
    def minibatch_size(self) -> int:
        return self.batch_size or self.update_steps
