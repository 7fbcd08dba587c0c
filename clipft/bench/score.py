"""``clipft bench score``: scoring frames/s beside the encoder-only rate of the same model."""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from clipft.bench.common import RateProbe, write_figures


def synthetic_episode(frames: int, size: int = 224, seed: int = 0) -> np.ndarray:
    """(frames, size, size, 3) uint8 camera-like frames: a bright square sliding over a smooth background."""
    rng = np.random.default_rng(seed)
    ramp = np.linspace(40, 200, size)
    background = np.empty((size, size, 3))
    background[..., 0], background[..., 1], background[..., 2] = ramp[None, :], ramp[:, None], 90
    episode = np.repeat(background.astype(np.uint8)[None], frames, axis=0)
    side = size // 6
    for index in range(frames):
        left = int((size - side) * index / max(frames - 1, 1))
        episode[index, size // 3 : size // 3 + side, left : left + side] = rng.integers(180, 255, 3)
    return episode


class _Replay(gym.Env):
    """A gymnasium environment replaying camera frames (no physics): step k renders ``frames[k]``."""

    metadata = {"render_modes": ["rgb_array"]}
    render_mode = "rgb_array"
    observation_space = gym.spaces.Box(0, 1, (1,), np.float32)
    action_space = gym.spaces.Box(-1, 1, (1,), np.float32)

    def __init__(self, frames: np.ndarray) -> None:
        self.frames = frames

    def reset(self, *, seed=None, options=None):
        self.index = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.index += 1
        return np.zeros(1, np.float32), 0.0, False, self.index == len(self.frames) - 1, {}

    def render(self) -> np.ndarray:
        return self.frames[self.index]


def measure_vector_reward(model, episode: np.ndarray, envs: int, repeats: int) -> dict:
    """Rewards/s of ``VecClipReward`` over ``envs`` environments replaying ``episode`` (a batched
    forward of ``envs`` frames a step) beside the encoder-only rate at that batch size; medians of
    ``repeats`` alternating runs, as ``measure_score``."""
    import torch
    from stable_baselines3.common.vec_env import DummyVecEnv

    from clipft.score.reward import RenderFrame, VecClipReward

    vector = VecClipReward(DummyVecEnv([lambda: RenderFrame(_Replay(episode)) for _ in range(envs)]), model)
    actions = np.zeros((envs, 1), np.float32)
    steps = len(episode) - 1
    inputs = model.scorer.model_inputs(np.repeat(episode[:1], envs, axis=0))

    def rewards() -> None:
        vector.reset()
        for _ in range(steps):
            vector.step(actions)

    def encoder_only() -> None:
        with torch.no_grad():
            for _ in range(steps + 1):
                model.scorer.model.encode_image(inputs)

    rewards()  # warm-up
    encoder, rewarded = [], []
    for repeat in range(repeats):
        order = (encoder, encoder_only), (rewarded, rewards)
        for times, work in order if repeat % 2 == 0 else order[::-1]:
            times.append(_timed(work))
    vector.close()
    return {
        "vector_envs": envs,
        "vector_encoder_only_images_per_s": (steps + 1) * envs / float(np.median([wall for wall, _ in encoder])),
        "vector_rewards_per_s": steps * envs / float(np.median([wall for wall, _ in rewarded])),
        "vector_over_encoder_only": float(
            np.median(
                [
                    steps * encode[0] / ((steps + 1) * reward[0])
                    for encode, reward in zip(encoder, rewarded, strict=True)
                ]
            )
        ),
    }


def _timed(work) -> tuple[float, float]:
    """(wall, CPU) seconds of ``work()`` (CPU: this process, every thread)."""
    wall, cpu = time.perf_counter(), time.process_time()
    work()
    return time.perf_counter() - wall, time.process_time() - cpu


def measure_score(
    architecture: str, frames: int, batch_size: int = 64, image_size: int = 224, repeats: int = 3, envs: int = 16
) -> dict:
    """Scoring speed (frames/s) beside the encoder-only rate of the same model, in one process.

    Encoder only: the model's batched image forward on preprocessed, normalised inputs of
    ``batch_size`` frames. Scoring: ``ProgressModel.score_episode`` on camera frames in memory
    (crop and bicubic resize, normalisation, forward, R1 - R2 and progress). The two alternate
    ``repeats`` times (which goes first alternates too); rates are medians and the ratio is the
    median of the repeats' ratios, per wall second and per CPU second (the CPU ratio counts the
    preprocessing thread's work, which the wall ratio hides when a second core is free).
    Command: ``clipft score`` of the same frames as a folder of PNGs (reading and decoding,
    scoring, writing scores.csv, summary.json and one plot). Vector reward: ``measure_vector_reward``
    with ``envs`` environments, each replaying the frames.
    """
    import torch

    from clipft.models import ModelConfig
    from clipft.score import ProgressModel
    from clipft.score.command import score
    from clipft.score.config import ScoreConfig
    from clipft.tasks import TASKS

    task = TASKS["drawer-open"]
    torch.manual_seed(0)
    model_config = ModelConfig(architecture=architecture)
    model = ProgressModel(model_config, task.t1, task.t2, batch_size=batch_size)
    episode = synthetic_episode(frames, image_size)
    scorer = model.scorer
    batches = [scorer.model_inputs(episode[start : start + batch_size]) for start in range(0, frames, batch_size)]

    def encoder_only() -> None:
        with torch.no_grad():
            for batch in batches:
                scorer.model.encode_image(batch)

    with torch.no_grad():
        scorer.model.encode_image(batches[0])  # warm-up
    model.score_episode(episode[: 2 * batch_size])
    encoder, scoring = [], []
    for repeat in range(repeats):
        order = (encoder, encoder_only), (scoring, lambda: model.score_episode(episode))
        for times, work in order if repeat % 2 == 0 else order[::-1]:
            times.append(_timed(work))
    wall_ratios = [encode[0] / scored[0] for encode, scored in zip(encoder, scoring, strict=True)]
    cpu_ratios = [encode[1] / scored[1] for encode, scored in zip(encoder, scoring, strict=True)]

    from PIL import Image

    folder = Path(tempfile.mkdtemp(prefix="clipft-bench-score-"))
    try:
        for index, frame in enumerate(episode):
            Image.fromarray(frame).save(folder / f"{index:05d}.png")
        cfg = ScoreConfig(
            source=str(folder),
            model=model_config,
            task=task.name,
            output=str(folder / "out"),
            batch_size=batch_size,
            plots=1,
            threads=torch.get_num_threads(),
        )
        start = time.perf_counter()
        score(cfg, progress_factory=RateProbe())
        command = frames / (time.perf_counter() - start)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return {
        "architecture": architecture,
        "frames": frames,
        "batch_size": batch_size,
        "camera_size": image_size,
        "repeats": repeats,
        "encoder_only_images_per_s": frames / float(np.median([wall for wall, _ in encoder])),
        "scoring_frames_per_s": frames / float(np.median([wall for wall, _ in scoring])),
        "over_encoder_only": float(np.median(wall_ratios)),
        "over_encoder_only_per_cpu_second": float(np.median(cpu_ratios)),
        "command_frames_per_s": command,
        **measure_vector_reward(model, episode[: max(2, frames // envs)], envs, repeats),
    }


@dataclass
class BenchScoreConfig:
    """Scoring speed (frames/s) beside the encoder-only rate of the same model.

    Example: clipft bench score --architectures clipft-tiny-p16-112 --batch-size 64 --repeats 3
    """

    architectures: str = "clipft-tiny-p16-112,ViT-B-32"
    """Comma list of architectures."""
    frames: int = 0
    """Frames scored (0: 512 for tiny models, 64 otherwise)."""
    batch_size: int = 64
    """Frames per model forward."""
    threads: int = 1
    """Torch threads."""
    repeats: int = 3
    """Alternating repeats of encoder-only and scoring (rates and ratio: medians)."""
    envs: int = 16
    """Environments of the vector reward (``VecClipReward``: one batched forward of this many frames a step)."""
    json: Path | None = None
    """Also write the figures to this JSON file."""


def bench_score(cfg: BenchScoreConfig) -> int:
    """Run the benchmark, print its table (and write --json); 0 when done."""
    import torch

    torch.set_num_threads(cfg.threads)
    print(
        f"clipft bench score: 224x224 camera frames, batches of {cfg.batch_size}, "
        f"{torch.get_num_threads()} torch threads, {os.cpu_count()} CPUs"
    )
    results = []
    for architecture in cfg.architectures.split(","):
        frames = cfg.frames or (512 if architecture.startswith("clipft-tiny") else 64)
        result = measure_score(architecture, frames, cfg.batch_size, repeats=cfg.repeats, envs=cfg.envs)
        results.append(result)
        print(
            f"  {architecture:22s} encoder only {result['encoder_only_images_per_s']:7.1f} images/s   "
            f"scoring {result['scoring_frames_per_s']:7.1f} frames/s ({result['over_encoder_only']:.2f} x, "
            f"{result['over_encoder_only_per_cpu_second']:.2f} x per CPU second, target >= 0.8)   "
            f"clipft score of PNG files {result['command_frames_per_s']:7.1f} frames/s\n"
            f"  {'':22s} vector reward, {cfg.envs} environments: {result['vector_rewards_per_s']:7.1f} rewards/s, "
            f"encoder only at batch {cfg.envs} {result['vector_encoder_only_images_per_s']:7.1f} images/s "
            f"({result['vector_over_encoder_only']:.2f} x, target >= 0.8)"
        )
    write_figures(results, cfg.json)
    return 0
