"""Shared test set-up: headless rendering, no Hub access, a fake scene for collector logic."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("HF_HUB_OFFLINE", "1")
# Every LeRobotDataset opened copies its parquet files into the datasets cache (one new entry per
# temporary dataset): keep the tests' copies in a folder of their own, removed when pytest exits.
_DATASETS_CACHE = tempfile.mkdtemp(prefix="clipft-tests-hf-datasets-")
os.environ["HF_DATASETS_CACHE"] = _DATASETS_CACHE
atexit.register(shutil.rmtree, _DATASETS_CACHE, ignore_errors=True)

from dataclasses import dataclass  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402


@dataclass(frozen=True)
class FakeObservation:
    robot_position: np.ndarray
    gripper_opening: float
    object_position: np.ndarray
    target_position: np.ndarray
    raw: np.ndarray

    @property
    def y(self) -> float:
        return -float(np.linalg.norm(self.target_position - self.object_position))


class FakeScene:
    """A 1-D world: the handle sits at x = positions[k] at step k, the target at x = 0."""

    def __init__(self, positions: list[float], image_size: int = 8):
        self.positions = positions
        self.image_size = image_size
        self.step_index = 0

    def _observation(self) -> FakeObservation:
        x = self.positions[self.step_index]
        return FakeObservation(
            robot_position=np.array([x, 0.0, 0.0]),
            gripper_opening=1.0,
            object_position=np.array([x, 0.0, 0.0]),
            target_position=np.zeros(3),
            raw=np.zeros(39),
        )

    def reset(self, variation) -> FakeObservation:
        self.step_index = 0
        return self._observation()

    def step(self, action, substeps: int = 1, evaluate: bool = True):
        self.step_index += 1
        observation = self._observation()
        return observation, self.evaluate(observation, action) if evaluate else None

    def evaluate(self, observation, action) -> dict:
        """The simulator's own success (within 1 cm), as MetaWorldScene.evaluate."""
        return {"success": self.success_distance(observation) < 0.01}

    def render(self) -> np.ndarray:
        return np.full((self.image_size, self.image_size, 3), self.step_index % 256, dtype=np.uint8)

    def success_distance(self, observation) -> float:
        return abs(float(observation.object_position[0]))


class FixedPolicy:
    def reset(self, first) -> None:
        pass

    def act(self, observation) -> np.ndarray:
        return np.zeros(4, dtype=np.float32)


@pytest.fixture(autouse=True)
def one_core_for_auto_workers(monkeypatch):
    """``workers: 0`` (auto) resolves as on a one-core machine, so a test runs in one process unless
    it asks for workers: the same path on a laptop and a many-core CI runner (test_workers.py
    checks the resolution itself)."""
    monkeypatch.setattr("clipft.workers.available_cpus", lambda: 1)


@pytest.fixture
def fake_scene_factory():
    return FakeScene


class Progress:
    """A tqdm stand-in for the library's progress hooks; ``on_update(n)`` runs at the n-th update."""

    def __init__(self, on_update=None):
        self.on_update = on_update
        self.updates = 0

    def __call__(self, **kwargs):
        return self

    def update(self, count):
        self.updates += 1
        if self.on_update:
            self.on_update(self.updates)

    def set_postfix(self, **kwargs):
        pass

    def set_postfix_str(self, text):
        pass

    def close(self):
        pass


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "faults: kills clipft processes with SIGKILL and resumes them (make faults runs the full check)"
    )


@pytest.fixture(scope="session")
def tiny_weights(tmp_path_factory) -> str:
    """A random tiny CLIP (clipft-tiny-p16-112, torch seed 0) saved as a checkpoint file, for tests
    that score with fixed weights."""
    import torch

    from clipft.models import ModelConfig, load_model

    torch.manual_seed(0)
    model, *_ = load_model(ModelConfig(architecture="clipft-tiny-p16-112"))
    path = tmp_path_factory.mktemp("model") / "tiny.pt"
    torch.save(model.state_dict(), path)
    return str(path)


def lockstep_pair(task: str, trials: int, perturbation=None):
    """Two lockstep renderers over the same MetaWorld trials at the fast path's 112-px view: one draws each
    scene's fixed part once, the other whole scenes. With ``perturbation`` each trial k draws it from [0, 9, k]."""
    from clipft.sim.lockstep_render import LockstepRenderer
    from clipft.sim.metaworld_scene import ImageView, MetaWorldScene, Variation
    from clipft.tasks import PAPER_TASKS

    view = ImageView(224, (56, 28, 224, 196), 112)
    worlds = [
        [
            MetaWorldScene(PAPER_TASKS[task], view=view, mesh_cell=0.004, perturbation=perturbation)
            for _ in range(trials)
        ]
        for _ in range(2)
    ]
    for scenes in worlds:
        for trial, scene in enumerate(scenes):
            scene.reset(Variation.for_episode(0, trial))
            if perturbation is not None:
                scene.perturb([0, 9, trial])
    return worlds, [LockstepRenderer(scenes, 112) for scenes in worlds]
