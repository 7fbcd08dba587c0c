"""The paper's PPO baseline (section 4.2, Table 2) with stable-baselines3, and its evaluation trials.

One policy learns the six MetaWorld tasks. Its input is the paper's
``[i/N, x_o[t], x_R[t], x_o[t-1], x_R[t-1]]``: the task id i (1-based, in the order of
``cfg.tasks``) over the task count N, the handle and end-effector (hand) positions now and one
control step before (the same as now at the first step); the handle's target is not an input.
The action is MetaWorld's xyz command in [-1, 1] with the gripper held closed (+1), exactly what
the randomized controller commands through ``SimWorld``, held for ``substeps`` MetaWorld
steps (8: the paper's 0.1 s control step) by the same ``MetaWorldScene.step``. The reward is
MetaWorld's, of the state a control step ends in (its last MetaWorld step), where the
observation and success are taken too.

Actor and critic are separate MLPs of two tanh hidden layers of ``cfg.hidden`` units; the actor's
output layer is tanh (the Gaussian's mean), the critic's linear. Table 2's two learning rates are
two Adam parameter groups (actor with the action log-std; critic), held constant.

A run folder holds ``config.yaml``, ``metrics.jsonl``/``metrics.csv`` (one row per PPO update),
``checkpoints/episode-N`` (stable-baselines3 model zip with the optimizer, and ``state.json``
with the step, episode and per-environment counters; the last ``keep_checkpoints`` kept) and, at
the end, ``policy.zip``: the policy in stable-baselines3's own format
(``clipft.baseline.ppo.PaperPPO.load(path)``, or plain ``stable_baselines3.PPO.load`` with clipft
installed), which ``clipft eval`` takes as a column (``kind: ppo``).
"""

from __future__ import annotations

import json
import math
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from clipft.baseline.config import PPOConfig
from clipft.errors import ConfigError
from clipft.interrupt import StopRequest
from clipft.sim.metaworld_scene import VARIATIONS_PER_SEED, MetaWorldScene, Observation, Variation, load_simulator
from clipft.tasks import TaskSpec, resolve_tasks
from clipft.train.run_folder import (
    METRICS,
    append_metrics,
    check_run_folder,
    checkpoints,
    metrics_to_csv,
    save_config,
    write_checkpoint,
)

POLICY = "policy.zip"
STATE = "state.json"
MODEL = "model.zip"
REWARD_NORMALIZER = "vec_normalize.pkl"
INPUT_SIZE = 13
GRIPPER_CLOSED = 1.0


def policy_inputs(task_number: int, task_count: int, object_now, robot_now, object_before, robot_before) -> np.ndarray:
    """The paper's policy input [i/N, x_o[t], x_R[t], x_o[t-1], x_R[t-1]] as float32.

    Positions are (3,) for one observation or (K, 3) for K at once (then the result is (K, 13)).
    """
    parts = [np.asarray(part, dtype=np.float64) for part in (object_now, robot_now, object_before, robot_before)]
    task = np.full((*parts[0].shape[:-1], 1), task_number / task_count)
    return np.concatenate([task, *parts], axis=-1).astype(np.float32)


_BENCHMARKS: dict[tuple[str, int], object] = {}


def _benchmark(env_id: str, seed: int):
    """MT1(env_id, seed), built once per process (about 1 s each)."""
    key = (env_id, seed)
    if key not in _BENCHMARKS:
        load_simulator()
        import metaworld

        _BENCHMARKS[key] = metaworld.MT1(env_id, seed=seed)
    return _BENCHMARKS[key]


class MultiTaskEnv(gym.Env):
    """One training environment that runs the tasks in turn, one MuJoCo scene per task.

    Environment ``k`` of ``n`` starts its ``j``-th episode (0-based) on task ``(k + j) mod N``
    with variation ``(j n + k) mod 50`` of ``MT1(task, seed)``, so the sequence of episodes is a
    function of the counters alone and a resumed run continues it. Episodes last
    ``episode_steps`` steps (time-limit truncation; MetaWorld never terminates).
    """

    metadata = {"render_modes": ["rgb_array"]}
    render_mode = "rgb_array"

    def __init__(
        self,
        tasks: list[TaskSpec],
        env_index: int,
        env_count: int,
        seed: int,
        episode_steps: int,
        completed: int = 0,
        substeps: int = 1,
        scenes: list[MetaWorldScene] | None = None,
    ):
        super().__init__()
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (INPUT_SIZE,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.tasks = tasks
        self.env_index = env_index
        self.env_count = env_count
        self.seed = seed
        self.episode_steps = episode_steps
        self.substeps = substeps
        self.completed = completed
        """Episodes this environment finished; the next reset starts episode number ``completed``."""
        self.finished: list[dict] = []
        """Stats of finished episodes, taken by the trainer after each update."""
        self._mujoco = load_simulator()
        if scenes is None:
            scenes = [MetaWorldScene(task, max_steps=episode_steps * substeps) for task in tasks]
        self._scenes = scenes
        self._started = completed
        self._env = None

    def episode_plan(self, episode: int) -> tuple[int, Variation]:
        """(task position, variation) of this environment's ``episode``-th episode."""
        number = (self.env_index + episode) % len(self.tasks)
        index = (episode * self.env_count + self.env_index) % VARIATIONS_PER_SEED
        return number, Variation(self.seed, index)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._number, variation = self.episode_plan(self._started)
        self._started += 1
        self.task = self.tasks[self._number]
        self._scene = self._scenes[self._number]
        self._env = self._scene.env
        self._env.set_task(_benchmark(self.task.env_id, variation.seed).train_tasks[variation.index])
        self._env.reset()
        # as MetaWorldScene.reset: the first observation after reset can be stale
        self._mujoco.mj_forward(self._env.model, self._env.data)
        self._before = Observation.from_env(self._env, self._env._get_obs())
        self._steps, self._return = 0, 0.0
        self._success = self._metaworld_success = False
        self._variation = variation
        return self._inputs(self._before), {}

    def _inputs(self, observation: Observation) -> np.ndarray:
        return policy_inputs(
            self._number + 1,
            len(self.tasks),
            observation.object_position,
            observation.robot_position,
            self._before.object_position,
            self._before.robot_position,
        )

    def step(self, action):
        command = np.clip(np.asarray(action, dtype=np.float64).reshape(3), -1.0, 1.0)
        # one control step: the action held for substeps MetaWorld steps, as SimWorld.act
        observation, info = self._scene.step(np.append(command, GRIPPER_CLOSED), self.substeps)
        reward = float(info["unscaled_reward"])  # what env.step returned for the last MetaWorld step
        inputs = self._inputs(observation)
        self._before = observation
        self._steps += 1
        self._return += float(reward)
        offset = observation.target_position - observation.object_position
        distance = self.task.success_distance_of(tuple(float(value) for value in offset))
        self._success |= distance <= self.task.success_distance
        self._metaworld_success |= bool(info.get("success", False))
        truncated = self._steps >= self.episode_steps
        if truncated:
            self.completed += 1
            self.finished.append(
                {
                    "task": self.task.name,
                    "return": self._return,
                    "success": self._success,
                    "metaworld_success": self._metaworld_success,
                    "final_distance": distance,
                }
            )
        return inputs, float(reward), False, truncated, {}

    def render(self) -> np.ndarray:
        """The running task's camera image, (H, W, 3) uint8, through ``MetaWorldScene.render``."""
        return self._scene.render()

    def close(self) -> None:
        for scene in self._scenes:
            scene.close()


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
    }
    return model


def make_envs(cfg: PPOConfig, tasks: list[TaskSpec], completed: list[int], checkpoint: Path | None = None):
    """The training environments (a DummyVecEnv, inside VecNormalize when rewards are normalised)."""
    # scenes task by task: each task's first scene builds its MT1(seed 0) (about 1 s), the others reuse it
    scenes = [
        [
            MetaWorldScene(task, cfg.reward_camera, cfg.reward_image_size, max_steps=cfg.episode_steps * cfg.substeps)
            for _ in range(cfg.envs)
        ]
        for task in tasks
    ]
    envs = [
        MultiTaskEnv(
            tasks,
            index,
            cfg.envs,
            cfg.seed,
            cfg.episode_steps,
            completed[index],
            cfg.substeps,
            [scenes[number][index] for number in range(len(tasks))],
        )
        for index in range(cfg.envs)
    ]
    if cfg.reward == "clip":
        envs = clip_reward_envs(cfg, envs)
    vector = DummyVecEnv([lambda env=env: env for env in envs])
    if not cfg.normalize_reward:
        return vector
    if checkpoint is not None and (checkpoint / REWARD_NORMALIZER).is_file():
        return VecNormalize.load(str(checkpoint / REWARD_NORMALIZER), vector)
    return VecNormalize(vector, norm_obs=False, norm_reward=True, gamma=cfg.gamma)


def clip_reward_envs(cfg: PPOConfig, envs: list[MultiTaskEnv]) -> list[gym.Env]:
    """The environments with the reward of ``cfg.reward_model`` (one model loaded for all of them)."""
    from clipft.score.api import ProgressModel
    from clipft.score.reward import ClipReward

    first = envs[0].tasks[0]
    model = ProgressModel(cfg.reward_model, first.t1, first.t2)
    return [ClipReward(env, model, texts=lambda unwrapped: (unwrapped.task.t1, unwrapped.task.t2)) for env in envs]


def training_envs(env) -> list[MultiTaskEnv]:
    return [environment.unwrapped for environment in (env.venv if isinstance(env, VecNormalize) else env).envs]


class _UpdateHook(BaseCallback):
    """Stops a rollout at a stop request, and times the rollout."""

    def __init__(self, stop):
        super().__init__()
        self.stop = stop
        self.stopped = False
        self.rollout_end = None

    def _on_step(self) -> bool:
        if self.stop:
            self.stopped = True
            return False
        return True

    def _on_rollout_end(self) -> None:
        self.rollout_end = time.perf_counter()


@dataclass
class PPOResult:
    run: Path
    episodes: int
    timesteps: int
    complete: bool
    policy: Path | None
    success: float
    """clipft-rule success (any step) over the last 100 training episodes."""


_RESUMABLE_CHANGES = ("resume", "episodes", "checkpoint_every", "keep_checkpoints", "threads")
"""Settings a resumed run may change (its length and housekeeping, not what it learns)."""


def latest_checkpoint(run: Path) -> Path | None:
    complete = [path for path in checkpoints(run, "episode", STATE) if (path / MODEL).is_file()]
    return complete[-1] if complete else None


def prepare_run(cfg: PPOConfig) -> Path | None:
    """Check the run folder; return the checkpoint to resume from (or None). Never overwrites."""
    check_run_folder(cfg, PPOConfig, "clipft baseline ppo", _RESUMABLE_CHANGES)
    if not cfg.resume:
        return None
    return latest_checkpoint(Path(cfg.output))


def save_checkpoint(model: PaperPPO, run: Path, state: dict, keep: int) -> Path:
    """checkpoints/episode-N (``run_folder.write_checkpoint``): the model zip and the reward
    normaliser, then state.json (written last: marks it complete)."""

    def write(folder: Path) -> None:
        timesteps = model.num_timesteps
        model.num_timesteps = state["timesteps"]
        model.save(folder / MODEL)
        model.num_timesteps = timesteps
        normalizer = model.get_vec_normalize_env()
        if normalizer is not None:
            normalizer.save(str(folder / REWARD_NORMALIZER))

    return write_checkpoint(run, "episode", state["episodes"], write, STATE, json.dumps(state) + "\n", keep)


def _torch_seed(seed: int, episodes: int) -> int:
    return (seed * 1_000_003 + episodes) % (2**31)


def train_ppo(cfg: PPOConfig, progress_factory=None) -> PPOResult:
    """Train (or, with ``cfg.resume``, continue) the PPO baseline; see the module docstring."""
    cfg.validate()
    run = Path(cfg.output)
    checkpoint = prepare_run(cfg)
    torch.set_num_threads(cfg.threads)
    tasks = resolve_tasks(cfg.tasks)
    if checkpoint is not None:
        state = json.loads((checkpoint / STATE).read_text())
    else:
        state = {"episodes": 0, "timesteps": 0, "updates": 0, "env_episodes": [0] * cfg.envs}
    env = make_envs(cfg, tasks, state["env_episodes"], checkpoint)
    environments = training_envs(env)
    if checkpoint is not None:
        model = PaperPPO.load(checkpoint / MODEL, env=env, device="cpu")
        model.num_timesteps = state["timesteps"]
        model._last_obs = None  # start the new environments with a reset
    else:
        model = build_model(cfg, env, tasks)
        save_config(cfg, run / "config.yaml", "clipft baseline ppo")
    model.set_logger(Logger(folder=None, output_formats=[]))
    model.set_random_seed(_torch_seed(cfg.seed, state["episodes"]))  # fresh action noise after a resume

    from tqdm import tqdm

    progress = (progress_factory or tqdm)(
        total=cfg.episodes, initial=min(state["episodes"], cfg.episodes), unit="episode", desc="ppo"
    )
    recent: deque = deque(maxlen=100)
    per_task: dict[str, deque] = {task.name: deque(maxlen=20) for task in tasks}
    checkpointed = state["episodes"]
    stop = StopRequest()
    with stop:
        while state["episodes"] < cfg.episodes and not stop:
            hook = _UpdateHook(stop)
            start = time.perf_counter()
            model.learn(cfg.update_steps, callback=hook, reset_num_timesteps=False, log_interval=None)
            if hook.stopped:  # stopped mid-rollout: no update happened; the checkpoint keeps the last one
                break
            end = time.perf_counter()
            finished = [episode for environment in environments for episode in environment.finished]
            for environment in environments:
                environment.finished.clear()
            state = {
                "episodes": state["episodes"] + len(finished),
                "timesteps": model.num_timesteps,
                "updates": state["updates"] + 1,
                "env_episodes": [environment.completed for environment in environments],
            }
            for episode in finished:
                recent.append(episode["success"])
                per_task[episode["task"]].append(episode["success"])
            row = {
                "update": state["updates"],
                "episodes": state["episodes"],
                "timesteps": state["timesteps"],
                "return": float(np.mean([episode["return"] for episode in finished])) if finished else None,
                "success": float(np.mean([episode["success"] for episode in finished])) if finished else None,
                "metaworld_success": float(np.mean([episode["metaworld_success"] for episode in finished]))
                if finished
                else None,
                "success_last_100": float(np.mean(recent)) if recent else None,
                "steps_per_s": cfg.update_steps / (end - start),
                "rollout_steps_per_s": cfg.update_steps / (hook.rollout_end - start),
                "update_s": end - hook.rollout_end,
                **{f"success/{name}": float(np.mean(values)) for name, values in per_task.items() if values},
                **{key: float(value) for key, value in model.logger.name_to_value.items() if key.startswith("train/")},
            }
            append_metrics(run, row)
            progress.update(len(finished))
            progress.set_postfix(
                success=f"{row['success_last_100']:.2f}" if recent else "-", steps_per_s=f"{row['steps_per_s']:.0f}"
            )
            if state["episodes"] - checkpointed >= cfg.checkpoint_every or state["episodes"] >= cfg.episodes:
                save_checkpoint(model, run, state, cfg.keep_checkpoints)
                checkpointed = state["episodes"]
        if state["episodes"] > checkpointed or (stop and latest_checkpoint(run) is None):
            save_checkpoint(model, run, state, cfg.keep_checkpoints)
    progress.close()
    env.close()
    if (run / METRICS).is_file():
        metrics_to_csv(run, leading=("update", "episodes"))
    complete = state["episodes"] >= cfg.episodes
    policy = None
    if complete:
        policy = run / POLICY
        model.save(policy)
    return PPOResult(
        run=run,
        episodes=state["episodes"],
        timesteps=state["timesteps"],
        complete=complete,
        policy=policy,
        success=float(np.mean(recent)) if recent else float("nan"),
    )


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


def run_policy_trials(
    policy,
    task: TaskSpec,
    variations: list[Variation],
    steps: int,
    stop=None,
    substeps: int | None = None,
    rngs: list[np.random.Generator] | None = None,
):
    """K trials of the policy in a SimWorld, no rendering: deterministic (the Gaussian's mean), or,
    given ``rngs`` (one numpy Generator per trial), stochastic: mean + std * N(0, 1) drawn from the
    trial's own generator and clipped to [-1, 1], as the policy acted in training.

    ``steps`` control steps of ``substeps`` MetaWorld steps each (None: the policy's training value).

    Returns clipft.control.closed_loop.TrialRecords with the controller's success bookkeeping
    (None if ``stop`` was raised). ``policy`` is a loaded PaperPPO or a path.
    """
    from clipft.control.closed_loop import TrialRecords
    from clipft.control.sim_world import SimWorld

    if not isinstance(policy, PPO):
        policy = load_policy(policy)
    trained = policy.clipft_meta["tasks"]
    number = trained.index(task.name) + 1
    substeps = policy.clipft_meta.get("substeps", 1) if substeps is None else substeps
    world = SimWorld(task, len(variations), render=False, steps=steps, substeps=substeps)
    try:
        observation = world.reset(variations)
        before = observation
        distances = [observation.success_distance]
        metaworld_any = np.zeros(world.trials, dtype=bool)
        for _ in range(steps):
            if stop:
                return None
            inputs = policy_inputs(
                number, len(trained), observation.object, observation.robot, before.object, before.robot
            )
            actions = policy_actions(policy, inputs, rngs)
            before = observation
            world.act(np.asarray(actions, dtype=np.float64))
            observation = world.observe()
            distances.append(observation.success_distance)
            metaworld_any |= observation.metaworld_success
    finally:
        world.close()
    distance = np.stack(distances, axis=1)
    return TrialRecords(
        distance=distance,
        success_any=(distance <= task.success_distance).any(axis=1),
        success_final=distance[:, -1] <= task.success_distance,
        metaworld_success_any=metaworld_any,
        metaworld_success_final=observation.metaworld_success,
    )
