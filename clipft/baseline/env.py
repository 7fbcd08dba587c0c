"""The PPO baseline's training environments: the paper's policy input over MetaWorld scenes.

The input is ``[i/N, x_o[t], x_R[t], x_o[t-1], x_R[t-1]]``: the task id i (1-based, in the order
of ``cfg.tasks``) over the task count N, the handle and end-effector (hand) positions now and
one control step before (the same as now at the first step); the handle's target is not an
input. The action is MetaWorld's xyz command in [-1, 1] with the gripper held closed (+1),
exactly what the randomized controller commands through ``SimWorld``, held for ``substeps``
MetaWorld steps by the same ``MetaWorldScene.step``. The reward is MetaWorld's, the sparse
success reward or nothing (``reward``), of the state a control step ends in; a clipft model's
reward, noise and the reach term come from ``clipft.baseline.rewards``' wrappers.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from clipft.baseline.config import PPOConfig
from clipft.sim.metaworld_scene import VARIATIONS_PER_SEED, MetaWorldScene, Observation, Variation, load_simulator
from clipft.tasks import TaskSpec

INPUT_SIZE = 13
GRIPPER_CLOSED = 1.0
REWARD_NORMALIZER = "vec_normalize.pkl"


def policy_inputs(task_number: int, task_count: int, object_now, robot_now, object_before, robot_before) -> np.ndarray:
    """The paper's policy input [i/N, x_o[t], x_R[t], x_o[t-1], x_R[t-1]] as float32.

    Positions are (3,) for one observation or (K, 3) for K at once (then the result is (K, 13)).
    """
    parts = [np.asarray(part, dtype=np.float64) for part in (object_now, robot_now, object_before, robot_before)]
    task = np.full((*parts[0].shape[:-1], 1), task_number / task_count)
    return np.concatenate([task, *parts], axis=-1).astype(np.float32)


def _reach_distance(observation: Observation) -> float:
    """Hand-to-object distance in metres (of the hand body, obs[0:3], and the object, obs[4:7])."""
    return float(np.linalg.norm(observation.object_position - observation.robot_position))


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
        reward: str = "metaworld",
    ):
        """``reward``: metaworld (MetaWorld's shaped reward), sparse (1 on a step that ends in success by
        the task's rule, else 0) or none (0: another reward is put in its place by a wrapper)."""
        super().__init__()
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (INPUT_SIZE,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.tasks = tasks
        self.env_index = env_index
        self.env_count = env_count
        self.seed = seed
        self.episode_steps = episode_steps
        self.substeps = substeps
        self.reward = reward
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
        return self._inputs(self._before), {"reach_distance": _reach_distance(self._before)}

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
        metaworld = float(info["unscaled_reward"])  # what env.step returned for the last MetaWorld step
        inputs = self._inputs(observation)
        self._before = observation
        self._steps += 1
        self._return += metaworld
        offset = observation.target_position - observation.object_position
        distance = self.task.success_distance_of(tuple(float(value) for value in offset))
        success = distance <= self.task.success_distance
        self._success |= success
        reward = {"metaworld": metaworld, "sparse": float(success)}.get(self.reward, 0.0)
        self._metaworld_success |= bool(info.get("success", False))
        truncated = self._steps >= self.episode_steps
        if truncated:
            self.completed += 1
            self.finished.append(
                {
                    "task": self.task.name,
                    "return": self._return,  # MetaWorld's, whatever the learner's reward
                    "success": self._success,
                    "metaworld_success": self._metaworld_success,
                    "final_distance": distance,
                }
            )
        return inputs, reward, False, truncated, {"reach_distance": _reach_distance(observation)}

    def render(self) -> np.ndarray:
        """The running task's camera image, (H, W, 3) uint8, through ``MetaWorldScene.render``."""
        return self._scene.render()

    def close(self) -> None:
        for scene in self._scenes:
            scene.close()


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
            reward=cfg.reward if cfg.reward in ("metaworld", "sparse") else "none",
        )
        for index in range(cfg.envs)
    ]
    envs = reward_envs(cfg, envs)
    vector = DummyVecEnv([lambda env=env: env for env in envs])
    if not cfg.normalize_reward:
        return vector
    if checkpoint is not None and (checkpoint / REWARD_NORMALIZER).is_file():
        return VecNormalize.load(str(checkpoint / REWARD_NORMALIZER), vector)
    return VecNormalize(vector, norm_obs=False, norm_reward=True, gamma=cfg.gamma)


def reward_envs(cfg: PPOConfig, envs: list[MultiTaskEnv]) -> list[gym.Env]:
    """The environments wrapped for ``cfg.reward`` and ``cfg.reach_weight`` (``clipft.baseline.rewards``):
    a clip reward with one model loaded for all of them, noise seeded per environment and by its
    completed episodes (a resumed run draws other noise), the reach term, then the learner's stats."""
    from clipft.baseline.rewards import NoiseReward, ReachShaping, RewardStats

    wrapped: list[gym.Env] = list(envs)
    if cfg.uses_model:
        from clipft.score.api import ProgressModel
        from clipft.score.reward import ClipReward

        first = envs[0].tasks[0]
        model = ProgressModel(cfg.reward_model, first.t1, first.t2)
        form = "signal" if cfg.reward == "clip" else "progress"
        wrapped = [
            ClipReward(
                env, model, texts=lambda unwrapped: (unwrapped.task.t1, unwrapped.task.t2), form=form, gamma=cfg.gamma
            )
            for env in wrapped
        ]
    elif cfg.reward == "noise":
        wrapped = [
            NoiseReward(env, cfg.noise_sigma, np.random.default_rng((cfg.seed, env.env_index, env.completed)))
            for env in wrapped
        ]
    if cfg.reach_weight > 0:
        wrapped = [ReachShaping(env, cfg.reach_weight, cfg.gamma) for env in wrapped]
    return [RewardStats(env) for env in wrapped]


def training_envs(env) -> list[MultiTaskEnv]:
    return [environment.unwrapped for environment in (env.venv if isinstance(env, VecNormalize) else env).envs]
