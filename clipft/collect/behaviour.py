"""The behaviour policy that drives collection: scripted experts with noise and reversals.

The fine-tune needs pairs of both orderings (y2 > y1 and y2 < y1) at every distance, so the
handle must travel its whole range in both directions within the data. The policy alternates
two phases:

- ``towards``: the task's own MetaWorld expert, which moves the handle to the goal;
- ``away``: the opposite task's expert (drawer-open for drawer-close, ...), which moves it back.
  That expert is shown the episode's initial handle position as its goal, because the
  opposite task's goal is where this task starts.

A phase ends when the handle reaches its end of the range (and dwells a few steps), at a
random early reversal, or at a time limit, so partial strokes from every distance occur too.
Gaussian noise is added to every motion command. Tasks without an opposite expert use
smoothed random exploration as their ``away`` phase.
"""

from __future__ import annotations

import numpy as np

from clipft.collect.config import BehaviourConfig
from clipft.sim.metaworld_scene import Observation
from clipft.tasks import TaskSpec


def _load_policy(class_name: str | None, task: TaskSpec):
    """A MetaWorld scripted policy by class name, or ``clipft:RearrangeExpert`` for clipft's own scenes."""
    if class_name is None:
        return None
    if class_name == "clipft:RearrangeExpert":
        from clipft.sim.rearrange import RearrangeExpert

        return RearrangeExpert(task.name)
    import metaworld.policies

    policy_class = getattr(metaworld.policies, class_name, None)
    return policy_class() if policy_class is not None else None


class BehaviourPolicy:
    """Noisy expert/reverse-expert alternation over one episode; seeded by an explicit generator."""

    def __init__(self, task: TaskSpec, rng: np.random.Generator, config: BehaviourConfig | None = None):
        self.task = task
        self.rng = rng
        self.config = config or BehaviourConfig()
        self._towards = _load_policy(task.expert, task)
        self._away = _load_policy(task.reverse_expert, task)
        self._axes = list(task.success_axes)
        self.reset(None)

    def reset(self, first: Observation | None) -> None:
        """Start a new episode from its first observation."""
        self._initial_object = None if first is None else first.object_position.copy()
        self.phase = "towards"
        if first is not None and self.config.start_away > 0 and self.rng.random() < self.config.start_away:
            self.phase = "away"
        self._phase_steps = 0
        self._dwell = 0
        self._moved = False
        self._explore_direction = np.zeros(3)
        self._recent_objects: list[np.ndarray] = []
        self._retreating = False
        self.reversals = 0

    def _distance_along_motion(self, a: np.ndarray, b: np.ndarray) -> float:
        return float(np.linalg.norm((a - b)[self._axes]))

    def _away_end(self, observation: Observation) -> np.ndarray:
        """The away phase's end: the rollout's start, or ``away_overshoot`` beyond it from the goal."""
        start = self._initial_object
        if not self.config.away_overshoot:
            return start
        outward = np.zeros(3)
        outward[self._axes] = (start - observation.target_position)[self._axes]
        norm = np.linalg.norm(outward)
        return start if norm == 0 else start + self.config.away_overshoot * outward / norm

    def _switch(self) -> None:
        self.phase = "away" if self.phase == "towards" else "towards"
        self._phase_steps = 0
        self._dwell = 0
        self._moved = False
        self._recent_objects = []
        self._retreating = True
        self.reversals += 1

    def act(self, observation: Observation) -> np.ndarray:
        """The next action (4,): xyz motion command in [-1, 1] and gripper effort."""
        config = self.config
        if self._initial_object is None:
            self._initial_object = observation.object_position.copy()
        end = observation.target_position if self.phase == "towards" else self._away_end(observation)
        self._recent_objects = (self._recent_objects + [observation.object_position])[-(config.stall_steps + 1) :]
        recent_travel = self._distance_along_motion(self._recent_objects[0], observation.object_position)
        self._moved = self._moved or recent_travel > 2 * config.stall_distance
        stalled = (
            self._moved and len(self._recent_objects) > config.stall_steps and recent_travel < config.stall_distance
        )
        at_end = stalled or self._distance_along_motion(observation.object_position, end) < config.end_tolerance
        self._dwell = self._dwell + 1 if at_end else 0
        if (
            self._dwell > config.end_dwell_steps
            or self._phase_steps >= config.phase_step_limit
            or (self._moved and self.rng.random() < config.reversal_probability)
        ):
            self._switch()
        self._phase_steps += 1
        # the hand lets go of the handle by rising (MetaWorld); a robot that carries its object never lets go
        self._retreating = (
            self._retreating
            and self.task.simulator == "metaworld"
            and self._phase_steps <= config.phase_step_limit // 4
        )

        if self._retreating and observation.robot_position[2] < observation.object_position[2] + config.retreat_height:
            action = np.array([0.0, 0.0, 1.0, 1.0])
        elif self.phase == "towards" and self._towards is not None:
            action = np.asarray(self._towards.get_action(observation.raw), dtype=np.float64)
        elif self.phase == "away" and self._away is not None:
            raw = observation.raw.copy()
            raw[-3:] = end  # the opposite task's goal is this episode's start (or beyond it: away_overshoot)
            action = np.asarray(self._away.get_action(raw), dtype=np.float64)
        else:  # no expert for this direction: smoothed random exploration
            self._explore_direction = 0.9 * self._explore_direction + 0.1 * self.rng.uniform(-1.0, 1.0, 3)
            action = np.concatenate([self._explore_direction * 5.0, [1.0]])
        action = action.copy()
        action[:3] += self.rng.normal(0.0, config.action_noise, 3)
        return np.clip(action, -1.0, 1.0).astype(np.float32)
