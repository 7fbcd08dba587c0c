"""The reward terms of the PPO baseline beside MetaWorld's own (``PPOConfig.reward``, ``reach_weight``).

``MultiTaskEnv`` gives MetaWorld's shaped reward, the sparse success reward or nothing, and the
hand-to-object distance in ``info["reach_distance"]``. These wrappers stack on it: a model's
reward (``clipft.score.reward.ClipReward``) or ``NoiseReward`` in its place, then
``ReachShaping`` adds the reach term, and ``RewardStats`` records what the learner was given.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class NoiseReward(gym.Wrapper):
    """Gaussian noise of ``sigma`` a step in place of the reward: a model-free control of a model's
    reward, of the same size (``info["model_reward"]``)."""

    def __init__(self, env: gym.Env, sigma: float, rng: np.random.Generator) -> None:
        super().__init__(env)
        self.sigma, self.rng = sigma, rng

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        noise = float(self.rng.normal(0.0, self.sigma))
        return observation, noise, terminated, truncated, {**info, "env_reward": reward, "model_reward": noise}


class ReachShaping(gym.Wrapper):
    """Adds ``weight`` x (gamma d[t] - d[t+1]): potential-based shaping (phi = -d) on the hand-to-object
    distance d in metres, from the wrapped environment's ``info["reach_distance"]``."""

    def __init__(self, env: gym.Env, weight: float, gamma: float) -> None:
        super().__init__(env)
        self.weight, self.gamma = weight, gamma

    def reset(self, **kwargs):
        observation, info = self.env.reset(**kwargs)
        self._distance = float(info["reach_distance"])
        return observation, info

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        distance = float(info["reach_distance"])
        reach = self.weight * (self.gamma * self._distance - distance)
        self._distance = distance
        return observation, reward + reach, terminated, truncated, {**info, "reach_reward": reach}


class RewardStats(gym.Wrapper):
    """Adds to each finished episode's stats (``MultiTaskEnv.finished``) the mean and standard
    deviation a step of the learner's reward and of the model's term (clip or noise), if any."""

    def reset(self, **kwargs):
        self._rewards, self._model = [], []
        return self.env.reset(**kwargs)

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        self._rewards.append(float(reward))
        model = info.get("clip_reward", info.get("model_reward"))
        if model is not None:
            self._model.append(float(model))
        if terminated or truncated:
            stats = {"reward_mean": float(np.mean(self._rewards)), "reward_std": float(np.std(self._rewards))}
            if self._model:
                stats |= {
                    "model_reward_mean": float(np.mean(self._model)),
                    "model_reward_std": float(np.std(self._model)),
                }
            self.env.unwrapped.finished[-1].update(stats)
        return observation, reward, terminated, truncated, info
