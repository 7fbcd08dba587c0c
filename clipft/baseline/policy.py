"""The PPO baseline's policy: Table 2's actor-critic and PPO, building, loading and acting.

Actor and critic are separate MLPs of two tanh hidden layers of ``cfg.hidden`` units; the actor's
output layer is tanh (the Gaussian's mean), the critic's linear. Table 2's two learning rates are
two Adam parameter groups (actor with the action log-std; critic), held constant. A saved policy
is stable-baselines3's own zip with clipft's task list (``clipft_meta``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.policies import ActorCriticPolicy

from clipft.baseline.config import PPOConfig
from clipft.errors import ConfigError
from clipft.tasks import TaskSpec


class PaperActorCriticPolicy(ActorCriticPolicy):
    """stable-baselines3's actor-critic with a tanh actor output and one Adam group per network.

    The actor group (policy MLP, action layer, action log-std) takes the algorithm's learning
    rate; the critic group (value MLP, value layer) takes ``critic_learning_rate``.
    """

    def __init__(self, *args, critic_learning_rate: float = 3e-4, **kwargs):
        self.critic_learning_rate = critic_learning_rate
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule) -> None:
        super()._build(lr_schedule)
        self.action_net = torch.nn.Sequential(self.action_net, torch.nn.Tanh())  # the paper's tanh actor output
        actor = [*self.mlp_extractor.policy_net.parameters(), *self.action_net.parameters(), self.log_std]
        critic = [*self.mlp_extractor.value_net.parameters(), *self.value_net.parameters()]
        if len(actor) + len(critic) != len(list(self.parameters())):
            raise RuntimeError("PaperActorCriticPolicy: a parameter is in neither the actor nor the critic group")
        self.optimizer = self.optimizer_class(
            [
                {"params": actor, "lr": lr_schedule(1), "name": "actor"},
                {"params": critic, "lr": self.critic_learning_rate, "name": "critic"},
            ],
            **self.optimizer_kwargs,
        )

    def _get_constructor_parameters(self) -> dict:
        return {**super()._get_constructor_parameters(), "critic_learning_rate": self.critic_learning_rate}


class PaperPPO(PPO):
    """PPO whose optimizer keeps one constant learning rate per parameter group (Table 2).

    stable-baselines3 sets every group to its one schedule before each update; here each group
    keeps its own rate. ``clipft_meta`` (tasks, inputs, episode length) is saved in the zip.
    """

    clipft_meta: dict = {}

    def _update_learning_rate(self, optimizers) -> None:
        for optimizer in optimizers if isinstance(optimizers, list) else [optimizers]:
            for group in optimizer.param_groups:
                self.logger.record(f"train/learning_rate_{group.get('name', 'all')}", group["lr"])

    def _excluded_save_params(self) -> list[str]:
        # the last observation belongs to the environments of the saving process, not to the policy
        return [*super()._excluded_save_params(), "_last_obs", "_last_episode_starts", "_last_original_obs"]


def build_model(cfg: PPOConfig, env, tasks: list[TaskSpec]) -> PaperPPO:
    policy_kwargs = {
        "net_arch": {"pi": [cfg.hidden, cfg.hidden], "vf": [cfg.hidden, cfg.hidden]},
        "activation_fn": torch.nn.Tanh,
        "log_std_init": math.log(cfg.action_std),
        "ortho_init": False,  # PyTorch's default initialisation, as the minimal PPO code
        "critic_learning_rate": cfg.critic_learning_rate,
    }
    model = PaperPPO(
        PaperActorCriticPolicy,
        env,
        learning_rate=cfg.actor_learning_rate,
        n_steps=cfg.update_steps // cfg.envs,
        batch_size=cfg.minibatch_size,
        n_epochs=cfg.epochs,
        gamma=cfg.gamma,
        gae_lambda=cfg.gae_lambda,
        clip_range=cfg.clip_range,
        ent_coef=cfg.entropy_coef,
        vf_coef=cfg.value_coef,
        max_grad_norm=cfg.max_grad_norm or math.inf,
        policy_kwargs=policy_kwargs,
        seed=cfg.seed,
        device="cpu",
        verbose=0,
    )
    model.set_logger(Logger(folder=None, output_formats=[]))  # no SB3-<date> folder in /tmp per model
    model.clipft_meta = {
        "tasks": [task.name for task in tasks],
        "inputs": "[i/N, x_o[t], x_R[t], x_o[t-1], x_R[t-1]]",
        "action": "xyz in [-1, 1], gripper held closed (+1)",
        "episode_steps": cfg.episode_steps,
        "substeps": cfg.substeps,
        "reward": cfg.reward,
        "reach_weight": cfg.reach_weight,
    }
    return model


def load_policy(path: str | Path) -> PaperPPO:
    """A policy saved by ``clipft baseline ppo`` (policy.zip or a checkpoint's model.zip)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"PPO policy {path} does not exist (train one with `clipft baseline ppo`)")
    try:
        model = PaperPPO.load(path, device="cpu")
    except Exception as error:  # a zip that is not a stable-baselines3 model
        raise ConfigError(f"{path} is not a stable-baselines3 policy saved by clipft baseline ppo ({error})") from error
    if not model.clipft_meta.get("tasks"):
        raise ConfigError(
            f"{path} is a stable-baselines3 model without clipft's task list (not from clipft baseline ppo)"
        )
    return model


def check_policy(path: str | Path, task_names: list[str], substeps: int = 1) -> None:
    """The policy loads, was trained on every task of the evaluation and with its control step
    (``substeps`` MetaWorld steps), checked before any trial."""
    meta = load_policy(path).clipft_meta
    trained = meta["tasks"]
    missing = [name for name in task_names if name not in trained]
    if missing:
        raise ConfigError(f"PPO policy {path} was trained on {', '.join(trained)}, not on {', '.join(missing)}")
    if meta.get("substeps", 1) != substeps:
        raise ConfigError(
            f"PPO policy {path} was trained with substeps={meta.get('substeps', 1)} MetaWorld steps per control "
            f"step; this evaluation uses substeps={substeps} (set --substeps={meta.get('substeps', 1)})"
        )


def policy_actions(policy, inputs: np.ndarray, rngs: list[np.random.Generator] | None = None) -> np.ndarray:
    """(K, 3) actions for K input rows: the Gaussian's mean, or with ``rngs`` (one per row) a sample
    mean + std * N(0, 1) from each row's own generator, clipped to the action space [-1, 1]."""
    with torch.no_grad():
        if rngs is None:
            actions, _ = policy.predict(inputs, deterministic=True)
            return np.asarray(actions, dtype=np.float64)
        tensor, _ = policy.policy.obs_to_tensor(inputs)
        gaussian = policy.policy.get_distribution(tensor).distribution
        mean, std = gaussian.mean.cpu().numpy(), gaussian.stddev.cpu().numpy()
    noise = np.stack([rng.standard_normal(mean.shape[1]) for rng in rngs])
    return np.clip(mean + std * noise, -1.0, 1.0)
