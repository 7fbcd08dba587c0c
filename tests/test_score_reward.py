"""The ClipReward gymnasium wrapper and `clipft baseline ppo --reward=clip`."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from clipft.baseline.config import PPOConfig
from clipft.errors import ConfigError
from clipft.models import ModelConfig
from clipft.score import ProgressModel
from clipft.score.reward import ClipReward
from clipft.tasks import TASKS


class Frames(gym.Env):
    """A fake environment: its frame at step k is ``frames[k]``, its own reward always 7; task by episode."""

    metadata = {"render_modes": ["rgb_array"]}
    render_mode = "rgb_array"

    def __init__(self, frames: np.ndarray, tasks: list[str]):
        self.frames, self.tasks, self.episode = frames, tasks, -1
        self.observation_space = gym.spaces.Box(0, 1, (1,), np.float32)
        self.action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        self.episode += 1
        self.task = TASKS[self.tasks[self.episode % len(self.tasks)]]
        self.index = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.index += 1
        return np.zeros(1, np.float32), 7.0, False, self.index == len(self.frames) - 1, {}

    def render(self):
        return self.frames[self.index]


def test_the_reward_is_the_models_signal_of_the_rendered_frames(tiny_weights):
    frames = np.random.default_rng(0).integers(0, 256, (6, 64, 64, 3), dtype=np.uint8)
    drawer, window = TASKS["drawer-open"], TASKS["window-close"]
    model = ProgressModel(
        ModelConfig(architecture="clipft-tiny-p16-112", pretrained=tiny_weights), drawer.t1, drawer.t2
    )
    env = ClipReward(
        Frames(frames, ["drawer-open", "window-close"]), model, texts=lambda env: (env.task.t1, env.task.t2)
    )
    for texts in ((drawer.t1, drawer.t2), (window.t1, window.t2)):  # the second episode runs the other task
        env.reset()
        rewards, infos = [], []
        for _ in range(len(frames) - 1):
            _, reward, _, truncated, info = env.step(np.zeros(1))
            rewards.append(reward)
            infos.append(info)
        assert truncated
        expected = model.with_texts(*texts).score_episode(frames).signal[1:]
        np.testing.assert_allclose(rewards, expected, rtol=1e-4, atol=1e-5)
        assert all(info["env_reward"] == 7.0 for info in infos)
    assert not np.allclose(expected, model.score_episode(frames).signal[1:])  # other texts, other reward


def test_the_progress_form_rewards_the_change_of_progress_since_the_first_frame(tiny_weights):
    frames = np.random.default_rng(1).integers(0, 256, (6, 64, 64, 3), dtype=np.uint8)
    drawer = TASKS["drawer-open"]
    model = ProgressModel(
        ModelConfig(architecture="clipft-tiny-p16-112", pretrained=tiny_weights), drawer.t1, drawer.t2
    )
    features = model.encode(frames)
    potential = model.signal_of_features(features, features[:1].expand_as(features))
    assert potential[0] == 0 and np.all(potential[1:] != 0)
    for gamma in (1.0, 0.9):
        env = ClipReward(Frames(frames, ["drawer-open"]), model, form="progress", gamma=gamma)
        env.reset()
        rewards = [env.step(np.zeros(1))[1] for _ in range(len(frames) - 1)]
        np.testing.assert_allclose(rewards, gamma * potential[1:] - potential[:-1], rtol=1e-4, atol=1e-5)
        if gamma == 1:  # undiscounted, an episode's rewards add up to its last frame's progress
            np.testing.assert_allclose(sum(rewards), potential[-1], rtol=1e-4, atol=1e-5)
    with pytest.raises(ValueError, match="form must be one of signal, progress"):
        ClipReward(Frames(frames, ["drawer-open"]), model, form="potential")


def test_a_clip_reward_without_weights_is_refused():
    with pytest.raises(ConfigError, match="--reward-model.pretrained"):
        PPOConfig(reward="clip").validate()
    with pytest.raises(ConfigError, match="reward clip_progress needs trained weights"):
        PPOConfig(reward="clip_progress").validate()


@pytest.mark.metaworld
def test_ppo_trains_on_the_clip_reward_of_rendered_frames(tiny_weights, tmp_path, monkeypatch):
    from clipft.baseline import policy
    from clipft.cli import main

    seen = []
    original = ClipReward.step

    def step(self, action):
        result = original(self, action)
        seen.append((result[1], result[4]["env_reward"]))
        return result

    monkeypatch.setattr(ClipReward, "step", step)
    output = tmp_path / "run"
    arguments = ["baseline", "ppo", f"--output={output}", "--tasks=drawer-open", "--episodes=2", "--reward=clip"]
    arguments += [f"--reward-model.pretrained={tiny_weights}", "--reward-image-size=64", "--episode-steps", "20"]
    arguments += ["--envs=2", "--update_steps=40", "--epochs=2", "--substeps=2"]
    assert main(arguments) == 0
    assert len(seen) == 40
    clip, metaworld = np.array(seen).T
    assert np.all(np.abs(clip) <= 2) and not np.allclose(clip, metaworld)
    assert policy.load_policy(output / "policy.zip").clipft_meta["reward"] == "clip"


@pytest.mark.parametrize("form", ["signal", "progress"])
def test_the_vector_reward_is_clip_reward_in_one_batch(tiny_weights, form):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from clipft.score.reward import RenderFrame, VecClipReward

    rng = np.random.default_rng(2)
    frames = [rng.integers(0, 256, (5, 64, 64, 3), dtype=np.uint8) for _ in range(2)]
    tasks = ["drawer-open", "window-close"]
    texts = [(TASKS[name].t1, TASKS[name].t2) for name in tasks]
    model = ProgressModel(ModelConfig(architecture="clipft-tiny-p16-112", pretrained=tiny_weights), *texts[0])
    vector = VecClipReward(
        DummyVecEnv([lambda k=k: RenderFrame(Frames(frames[k], [tasks[k]])) for k in range(2)]),
        model,
        texts=texts,
        form=form,
        gamma=0.9,
    )
    single = [
        ClipReward(Frames(frames[k], [tasks[k]]), model.with_texts(*texts[k]), form=form, gamma=0.9) for k in range(2)
    ]
    vector.reset()
    for env in single:
        env.reset()
    for step in range(2 * (len(frames[0]) - 1)):  # two episodes: the vector resets each env itself
        _, rewards, dones, infos = vector.step(np.zeros((2, 1)))
        expected = []
        for env in single:
            _, reward, _, truncated, _ = env.step(np.zeros(1))
            expected.append(reward)
            if truncated:
                env.reset()
        np.testing.assert_allclose(rewards, expected, rtol=1e-4, atol=1e-5)
        assert all(info["env_reward"] == 7.0 for info in infos)
        assert dones.tolist() == [step % 4 == 3] * 2
    with pytest.raises(ValueError, match="keep no reset_frame; wrap each in clipft.score.reward.RenderFrame"):
        VecClipReward(DummyVecEnv([lambda: Frames(frames[0], tasks[:1])]), model).reset()


def test_a_lerobot_reward_model_rewards_a_vector_as_vec_clip_reward(tmp_path):
    from lerobot.rewards.factory import make_reward_pre_post_processors
    from stable_baselines3.common.vec_env import DummyVecEnv
    from test_rewards import build, write_export

    from clipft.score.reward import RenderFrame, VecClipReward, VecRewardModel

    export = write_export(tmp_path / "export")
    reward_model = build(export)
    preprocessor, postprocessor = make_reward_pre_post_processors(reward_model.config)
    frames = np.random.default_rng(3).integers(0, 256, (4, 64, 64, 3), dtype=np.uint8)
    drawer = TASKS["drawer-open"]

    def vector():
        return DummyVecEnv([lambda: RenderFrame(Frames(frames, ["drawer-open"]))] * 2)

    lerobot = VecRewardModel(vector(), reward_model, preprocessor, postprocessor)
    clipft = VecClipReward(
        vector(), ProgressModel(ModelConfig(architecture=f"local-dir:{export}"), drawer.t1, drawer.t2)
    )
    lerobot.reset(), clipft.reset()
    for _ in range(2 * (len(frames) - 1)):  # across an episode's end
        _, rewards, _, infos = lerobot.step(np.zeros((2, 1)))
        np.testing.assert_allclose(rewards, clipft.step(np.zeros((2, 1)))[1], rtol=1e-4, atol=1e-5)
        assert all(info["env_reward"] == 7.0 for info in infos)
    assert np.abs(rewards).min() > 1e-4
