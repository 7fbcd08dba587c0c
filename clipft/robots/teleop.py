"""``clipft_scripted``: clipft collect's behaviour policy as a LeRobot teleoperator.

It drives a robot towards and away from the goal (noise, reversals, as in simulation) from the
robot's own observation, sent as feedback; for recording on simulated twins and for rehearsing a
real setup before a person teleoperates it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from lerobot.teleoperators import Teleoperator, TeleoperatorConfig

from clipft.sim.rearrange import COMMAND_LIMITS
from clipft.tasks import resolve_tasks


@TeleoperatorConfig.register_subclass("clipft_scripted")
@dataclass
class ClipftScriptedConfig(TeleoperatorConfig):
    """clipft collect's behaviour policy as a teleoperator (it reads the robot's observation as feedback)."""

    task: str = "box-rearrangement"
    seed: int = 0


class ClipftScripted(Teleoperator):
    config_class = ClipftScriptedConfig
    name = "clipft_scripted"

    def __init__(self, config: ClipftScriptedConfig):
        super().__init__(config)
        self.config = config
        self.task = resolve_tasks(config.task)[0]
        self._policy = None
        self._feedback = None
        self._episodes = 0

    @property
    def action_features(self) -> dict:
        if self.task.name == "chair-rearrangement":
            return {"linear.vel": float, "angular.vel": float}
        return {"delta_x": float, "delta_y": float}

    @property
    def feedback_features(self) -> dict:
        return {"object": (3,), "goal": (3,), "heading": float}

    @property
    def is_connected(self) -> bool:
        return self._policy is not None

    def connect(self, calibrate: bool = True) -> None:
        self.new_episode()

    def new_episode(self) -> None:
        from clipft.collect.behaviour import BehaviourPolicy

        rng = np.random.default_rng([self.config.seed, self._episodes])
        self._episodes += 1
        self._policy = BehaviourPolicy(self.task, rng)
        self._feedback = None

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        pass

    def configure(self) -> None:
        pass

    def send_feedback(self, feedback: dict) -> None:
        self._feedback = feedback

    def get_action(self) -> dict:
        from clipft.sim.metaworld_scene import Observation

        if self._feedback is None:
            raise RuntimeError("clipft_scripted needs the robot's observation first (send_feedback)")
        obj = np.asarray(self._feedback["object"], dtype=np.float64)
        goal = np.asarray(self._feedback["goal"], dtype=np.float64)
        raw = np.concatenate([obj, [self._feedback["heading"]], obj, goal])
        observation = Observation(obj, 1.0, obj.copy(), goal, raw)
        action = self._policy.act(observation)[:2] * COMMAND_LIMITS[self.task.name]
        keys = list(self.action_features)
        return {keys[0]: float(action[0]), keys[1]: float(action[1])}

    def disconnect(self) -> None:
        self._policy = None
