"""A gymnasium wrapper whose reward is a clipft model's signal R1 - R2 of the rendered frames.

As VLM-RMs replaces an environment's reward with a CLIP score of the rendered frame, this
wrapper renders the frame after every step and rewards the step with R1 - R2 of that frame
against the one before (cos(h[t] - h[t-1], g1) - cos(h[t] - h[t-1], g2): positive when the
change looks like T1 rather than T2). The environment's own reward is kept in
``info["env_reward"]`` (for comparison; the learner never sees it). The environment must
render RGB frames: ``render_mode="rgb_array"``, ``env.render()`` an (H, W, 3) uint8 array.

``form="progress"`` rewards instead the change of a potential (potential-based shaping, Ng et
al. 1999: it leaves the optimal policies as they are): phi[t] = R1 - R2 of h[t] - h[0], the
episode's progress against its first frame, and the step's reward gamma phi[t+1] - phi[t]. Over
an episode it telescopes to the progress of the last frame, so the per-step noise of the signal
does not add up as it does in a sum of signals.

Example::

    env = ClipReward(gymnasium.make("...", render_mode="rgb_array"), ProgressModel(model_config, t1, t2))

``clipft baseline ppo --reward=clip`` wraps its MetaWorld environments so, rendering each with
the camera and image size the model's data was collected with, the texts those of the task
the environment is running.

``VecClipReward`` gives the same rewards to a stable-baselines3 vector of environments, with one
batched forward a step for all of them: each environment, wrapped in ``RenderFrame``, keeps its
frame for it, and each frame is encoded once. ``VecRewardModel`` does the same
through LeRobot's reward-model API (``compute_reward`` of a ``lerobot.rewards`` model, clipft's or
another), for a user who holds the reward model as LeRobot builds it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from clipft.score.api import ProgressModel
from clipft.scoring import similarity_difference

FORMS = ("signal", "progress")


def _check_form(form: str, gamma: float) -> None:
    if form not in FORMS:
        raise ValueError(f"form must be one of {', '.join(FORMS)}, got {form!r}")
    if not 0 < gamma <= 1:
        raise ValueError(f"gamma must be in (0, 1], got {gamma}")


def _rendered(env: gym.Env, wrapper: str) -> np.ndarray:
    """``env.render()`` as an (H, W, 3) uint8 array; anything else is one clear error naming ``wrapper``."""
    frame = env.render()
    if not isinstance(frame, np.ndarray) or frame.ndim != 3 or frame.shape[-1] != 3:
        raise ValueError(
            f"{wrapper} needs env.render() to return an (H, W, 3) uint8 frame (render_mode='rgb_array'), "
            f"got {type(frame).__name__} {getattr(frame, 'shape', '')}"
        )
    return np.ascontiguousarray(frame, dtype=np.uint8)


class ClipReward(gym.Wrapper):
    """Replaces the reward of each step with the model's R1 - R2 of the frame after it and the one
    before (``form="signal"``), or with the change of its progress since the episode's first frame
    (``form="progress"``)."""

    def __init__(
        self,
        env: gym.Env,
        model: ProgressModel,
        texts: Callable[[gym.Env], tuple[str, str]] | None = None,
        scale: float = 1.0,
        form: Literal["signal", "progress"] = "signal",
        gamma: float = 1.0,
    ) -> None:
        """``texts``: called with the unwrapped environment at every reset for that episode's (T1, T2)
        (an environment that changes task between episodes); None: the model's own texts.
        ``gamma``: the learner's discount, for the progress form's shaping."""
        _check_form(form, gamma)
        super().__init__(env)
        self.model = model
        self.texts = texts
        self.scale = scale
        self.form = form
        self.gamma = gamma
        self._models: dict[tuple[str, str], ProgressModel] = {(model.t1, model.t2): model}
        self._episode_model = model
        self._before = None

    def _frame_features(self):
        return self._episode_model.encode(_rendered(self.env, "ClipReward")[None])

    def reset(self, **kwargs):
        observation, info = self.env.reset(**kwargs)
        if self.texts is not None:
            key = tuple(self.texts(self.env.unwrapped))
            if key not in self._models:
                self._models[key] = self.model.with_texts(*key)
            self._episode_model = self._models[key]
        self._before = self._first = self._frame_features()
        self._potential = 0.0  # the first frame's progress against itself
        return observation, info

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        now = self._frame_features()
        if self.form == "signal":
            clip = float(self._episode_model.signal_of_features(now, self._before)[0])
        else:
            potential = float(self._episode_model.signal_of_features(now, self._first)[0])
            clip = self.gamma * potential - self._potential
            self._potential = potential
        self._before = now
        info = {**info, "env_reward": reward, "clip_reward": clip}
        return observation, self.scale * clip, terminated, truncated, info


class RenderFrame(gym.Wrapper):
    """Keeps the frame rendered after the last step (``step_frame``) and after the last reset
    (``reset_frame``), for ``VecClipReward``: a vector environment resets a finished episode before
    its wrapper sees the step's frame. They are read with ``VecEnv.get_attr``, not passed in ``info``,
    which stable-baselines3's DummyVecEnv deep-copies every step."""

    step_frame: np.ndarray | None = None
    reset_frame: np.ndarray | None = None

    def reset(self, **kwargs):
        observation, info = self.env.reset(**kwargs)
        self.reset_frame = _rendered(self.env, "RenderFrame")
        return observation, info

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        self.step_frame = _rendered(self.env, "RenderFrame")
        return observation, reward, terminated, truncated, info


def _vector_frames(venv: VecEnv, name: str, indices=None, wrapper: str = "VecClipReward") -> np.ndarray:
    """(N, H, W, 3) frames ``name`` (step_frame or reset_frame) of the environments ``indices`` (all: None)."""
    try:
        frames = venv.get_attr(name, indices)
    except AttributeError:
        frames = [None]
    if any(frame is None for frame in frames):
        raise ValueError(f"{wrapper}: the environments keep no {name}; wrap each in clipft.score.reward.RenderFrame")
    return np.stack(frames)


class VecClipReward(VecEnvWrapper):
    """``ClipReward`` for a stable-baselines3 VecEnv whose environments are wrapped in ``RenderFrame``:
    every step's frames encoded in one batch, each environment's previous features kept.

    ``texts``: one (T1, T2) per environment; None: the model's own texts for all. ``info`` gets
    ``clip_reward`` and ``env_reward``, as from ``ClipReward``.
    """

    def __init__(
        self,
        venv: VecEnv,
        model: ProgressModel,
        texts: list[tuple[str, str]] | None = None,
        scale: float = 1.0,
        form: Literal["signal", "progress"] = "signal",
        gamma: float = 1.0,
    ) -> None:
        _check_form(form, gamma)
        if texts is not None and len(texts) != venv.num_envs:
            raise ValueError(f"texts: one (T1, T2) per environment, {venv.num_envs}, got {len(texts)}")
        super().__init__(venv)
        self.model, self.scale, self.form, self.gamma = model, scale, form, gamma
        pairs = [tuple(pair) for pair in texts] if texts is not None else [(model.t1, model.t2)] * venv.num_envs
        features = {(model.t1, model.t2): model.text_features}  # each pair's texts encoded once
        for pair in pairs:
            if pair not in features:
                features[pair] = model.with_texts(*pair).text_features
        self._texts = torch.stack([features[pair] for pair in pairs])  # (N, 2, E)

    def reset(self):
        observation = self.venv.reset()
        self._before = self._first = self.model.encode(_vector_frames(self.venv, "reset_frame"))
        self._potential = torch.zeros(self.num_envs, dtype=torch.float64)
        return observation

    def step_wait(self):
        observation, rewards, dones, infos = self.venv.step_wait()
        now = self.model.encode(_vector_frames(self.venv, "step_frame"))
        if self.form == "signal":
            clip = similarity_difference(now, self._before, self._texts).double()
        else:
            potential = similarity_difference(now, self._first, self._texts).double()
            clip = self.gamma * potential - self._potential
            self._potential = potential
        self._before = now
        finished = np.flatnonzero(dones)
        if len(finished):  # their next step starts from the reset frame
            features = self.model.encode(_vector_frames(self.venv, "reset_frame", finished.tolist()))
            self._before[finished] = features  # now's tensor: _first never is (a step reassigns _before)
            if self.form == "progress":
                self._first[finished] = features
                self._potential[finished] = 0.0
        clip = clip.numpy()
        for index, info in enumerate(infos):
            info["env_reward"], info["clip_reward"] = float(rewards[index]), float(clip[index])
        return observation, (self.scale * clip).astype(np.float32), dones, infos


class VecRewardModel(VecEnvWrapper):
    """A LeRobot reward model (``lerobot.rewards``: ``make_reward_model`` and its processors) as the
    reward of a stable-baselines3 VecEnv whose environments are wrapped in ``RenderFrame``.

    Each step sends one batch ``{image_key: images}`` through ``postprocessor(reward_model.compute_reward(
    preprocessor(batch)))``, images as LeRobot's datasets give them, floats in [0, 1]: (N, 2, 3, H, W)
    frame pairs (the frame before, then the frame) for a model whose ``observation_delta_indices``
    are [-1, 0], as clipft's, else (N, 3, H, W). For clipft's model this is the reward of
    ``VecClipReward`` (each frame encoded twice: once as the frame, once as the frame before).
    """

    def __init__(self, venv: VecEnv, reward_model, preprocessor=None, postprocessor=None, image_key: str = "") -> None:
        super().__init__(venv)
        config = reward_model.config
        self.reward_model = reward_model
        self.preprocessor = preprocessor or (lambda batch: batch)
        self.postprocessor = postprocessor or (lambda reward: reward)
        self.image_key = image_key or getattr(config, "image_key", "") or next(iter(config.image_features), "")
        if not self.image_key:
            raise ValueError("VecRewardModel: the reward model names no image feature; pass image_key")
        indices = config.observation_delta_indices
        if indices not in (None, [-1, 0]):
            raise ValueError(f"VecRewardModel takes one frame or the pair [-1, 0], not delta indices {indices}")
        self.pairs = indices == [-1, 0]

    def _images(self, name: str, indices=None) -> torch.Tensor:
        frames = _vector_frames(self.venv, name, indices, "VecRewardModel")
        return torch.from_numpy(frames).permute(0, 3, 1, 2).float() / 255.0

    def reset(self):
        observation = self.venv.reset()
        self._before = self._images("reset_frame")
        return observation

    def step_wait(self):
        observation, rewards, dones, infos = self.venv.step_wait()
        now = self._images("step_frame")
        images = torch.stack([self._before, now], dim=1) if self.pairs else now
        with torch.no_grad():
            reward = self.postprocessor(self.reward_model.compute_reward(self.preprocessor({self.image_key: images})))
        reward = reward.detach().cpu().double().numpy().reshape(self.num_envs)
        finished = np.flatnonzero(dones)
        if len(finished):  # their next step starts from the reset frame
            now[finished] = self._images("reset_frame", finished.tolist())
        self._before = now
        for index, info in enumerate(infos):
            info["env_reward"], info["model_reward"] = float(rewards[index]), float(reward[index])
        return observation, reward.astype(np.float32), dones, infos
