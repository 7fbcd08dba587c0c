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


@TeleoperatorConfig.register_subclass("clipft_keyboard_xy")
@dataclass
class ClipftKeyboardXYConfig(TeleoperatorConfig):
    """Arrow keys (or W/A/S/D) move an arm's end effector ``step`` metres in x/y per control step:
    LeRobot's ``keyboard_ee`` sends unit steps (-1, 0, 1) on the arrow keys only, for its own
    end-effector processors to scale."""

    step: float = 0.02
    """Metres per control step while a key is held (the box task's c)."""
    flip_x: bool = False
    """Right arrow moves -x instead of +x (a camera facing the robot)."""
    flip_y: bool = False
    """Up arrow moves -y instead of +y."""


KEY_DIRECTIONS = {
    "up": (0, 1),
    "w": (0, 1),
    "down": (0, -1),
    "s": (0, -1),
    "right": (1, 0),
    "d": (1, 0),
    "left": (-1, 0),
    "a": (-1, 0),
}
"""Key name (pynput's special-key name or character) -> (x, y) direction."""


def key_name(key) -> str | None:
    """pynput's key -> its name: the character of a character key, else the special key's name (up, ...)."""
    char = getattr(key, "char", None)
    if char:
        return char.lower()
    name = getattr(key, "name", None)
    return name.lower() if isinstance(name, str) else None


class ClipftKeyboardXY(Teleoperator):
    """Keyboard teleoperation of an arm driven by ``delta_x`` / ``delta_y`` (m): each held arrow key
    (or W/A/S/D) adds ``step`` along its axis per control step; Esc disconnects."""

    config_class = ClipftKeyboardXYConfig
    name = "clipft_keyboard_xy"

    def __init__(self, config: ClipftKeyboardXYConfig):
        super().__init__(config)
        self.config = config
        self.pressed: set[str] = set()
        self._listener = None
        self._connected = False

    @property
    def action_features(self) -> dict:
        return {"delta_x": float, "delta_y": float}

    @property
    def feedback_features(self) -> dict:
        return {}

    @property
    def is_connected(self) -> bool:
        return self._connected

    @property
    def is_calibrated(self) -> bool:
        return True

    def calibrate(self) -> None:
        pass

    def configure(self) -> None:
        pass

    def connect(self, calibrate: bool = True, listener: bool = True) -> None:
        """Start pynput's keyboard listener (``listener=False``: key events come from ``press``/``release``)."""
        if listener:
            try:
                from pynput import keyboard
            except Exception as error:  # ImportError, or no display to listen to
                raise ImportError(
                    f"clipft_keyboard_xy listens with pynput, which is missing or has no display here ({error}): "
                    "pip install pynput, and run where a keyboard and display are attached"
                ) from error
            self._listener = keyboard.Listener(on_press=self.press, on_release=self.release)
            self._listener.start()
        self._connected = True

    def press(self, key) -> None:
        name = key_name(key)
        if name == "esc":
            self.disconnect()
        elif name in KEY_DIRECTIONS:
            self.pressed.add(name)

    def release(self, key) -> None:
        self.pressed.discard(key_name(key))

    def get_action(self) -> dict:
        direction = np.zeros(2)
        for name in self.pressed:
            direction += KEY_DIRECTIONS[name]
        direction = np.clip(direction, -1, 1) * self.config.step
        if self.config.flip_x:
            direction[0] = -direction[0]
        if self.config.flip_y:
            direction[1] = -direction[1]
        return {"delta_x": float(direction[0]), "delta_y": float(direction[1])}

    def send_feedback(self, feedback: dict) -> None:
        pass

    def disconnect(self) -> None:
        if self._listener is not None:
            self._listener.stop()
            self._listener = None
        self._connected = False
        self.pressed.clear()
