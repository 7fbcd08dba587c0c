"""A gymnasium wrapper whose reward is a clipft model's signal R1 - R2 of the rendered frames.

As VLM-RMs replaces an environment's reward with a CLIP score of the rendered frame, this
wrapper renders the frame after every step and rewards the step with R1 - R2 of that frame
against the one before (cos(h[t] - h[t-1], g1) - cos(h[t] - h[t-1], g2): positive when the
change looks like T1 rather than T2). The environment's own reward is kept in
``info["env_reward"]`` (for comparison; the learner never sees it). The environment must
render RGB frames: ``render_mode="rgb_array"``, ``env.render()`` an (H, W, 3) uint8 array.

Example::

    env = ClipReward(gymnasium.make("...", render_mode="rgb_array"), ProgressModel(model_config, t1, t2))

``clipft baseline ppo --reward=clip`` wraps its MetaWorld environments so, rendering each with
the camera and image size the model's data was collected with, the texts those of the task
the environment is running.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np

from clipft.score.api import ProgressModel


class ClipReward(gym.Wrapper):
    """Replaces the reward of each step with the model's R1 - R2 of the frame after it and the one before."""

    def __init__(
        self,
        env: gym.Env,
        model: ProgressModel,
        texts: Callable[[gym.Env], tuple[str, str]] | None = None,
        scale: float = 1.0,
    ) -> None:
        """``texts``: called with the unwrapped environment at every reset for that episode's (T1, T2)
        (an environment that changes task between episodes); None: the model's own texts."""
        super().__init__(env)
        self.model = model
        self.texts = texts
        self.scale = scale
        self._models: dict[tuple[str, str], ProgressModel] = {(model.t1, model.t2): model}
        self._episode_model = model
        self._before = None

    def _frame_features(self):
        frame = self.env.render()
        if not isinstance(frame, np.ndarray) or frame.ndim != 3 or frame.shape[-1] != 3:
            raise ValueError(
                f"ClipReward needs env.render() to return an (H, W, 3) uint8 frame (render_mode='rgb_array'), "
                f"got {type(frame).__name__} {getattr(frame, 'shape', '')}"
            )
        return self._episode_model.encode(np.ascontiguousarray(frame, dtype=np.uint8)[None])

    def reset(self, **kwargs):
        observation, info = self.env.reset(**kwargs)
        if self.texts is not None:
            key = tuple(self.texts(self.env.unwrapped))
            if key not in self._models:
                self._models[key] = self.model.with_texts(*key)
            self._episode_model = self._models[key]
        self._before = self._frame_features()
        return observation, info

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        now = self._frame_features()
        signal = float(self._episode_model.signal_of_features(now, self._before)[0])
        self._before = now
        info = {**info, "env_reward": reward, "clip_reward": signal}
        return observation, self.scale * signal, terminated, truncated, info
