"""The task table: short names, MetaWorld ids, the paper's texts and success rules.

Everything that differs between tasks lives here, so the collector, the trainer and the
evaluator agree on names, prompts and what counts as success. This module imports nothing
heavy: the CLI reads it to validate flags before torch or mujoco are loaded.
"""

from __future__ import annotations

from dataclasses import dataclass

from clipft.errors import TaskError


@dataclass(frozen=True)
class TaskSpec:
    """One task: what to roll out, what to say about it, and when it is solved."""

    name: str
    """Short name used on the command line, e.g. ``drawer-open``."""
    env_id: str
    """MetaWorld v3 environment id, e.g. ``drawer-open-v3``."""
    t1: str
    """Instruction text T1 (paper Table 3)."""
    t2: str
    """Opposite text T2 (paper Table 3)."""
    success_distance: float
    """Handle-to-target tolerance of the paper's success rule, in metres."""
    success_axes: tuple[int, ...]
    """World axes (0=x, 1=y, 2=z) along which the success distance is measured.

    The paper states a 3D distance, but in MetaWorld v3 the handle-to-target offset off the
    handle's line of motion is constant over all variations (drawer 0.050 m in z, window
    0.095 m in y), larger than the tolerance, so the 3D rule can never be met. The distance
    is therefore measured along the handle's motion: drawer |dy|, window |dx|, door |dxy|.
    """
    episode_steps: int
    """Control steps of an evaluation episode (paper section 4.2: 1,000; 500 for windows)."""
    expert: str | None
    """MetaWorld scripted-policy class that moves the handle towards the goal."""
    reverse_expert: str | None
    """Scripted-policy class that moves the handle back, away from the goal."""
    simulator: str = "metaworld"
    """``metaworld`` (a MetaWorld v3 environment) or ``rearrange`` (clipft's own scenes, clipft.sim.rearrange)."""
    controller_defaults: tuple[tuple[str, float | bool], ...] = ()
    """The task's own controller gains (paper section 5.2), used where a suite leaves the controller at its defaults."""
    goal_signal: str = "per_axis"
    """How the Goal oracle scores a move: ``per_axis`` (the paper's eq., robot axes = world axes) or
    ``scalar`` (the decrease of the squared distance, the same for every input: a base whose
    inputs are velocities along its heading and about its axis)."""
    eval_positions: int = 0
    """Initial positions of an evaluation protocol (0: each trial its own variation)."""
    eval_trials_per_position: int = 0
    """Trials from each of the ``eval_positions`` in one protocol set (the paper's 5 positions x 6 trials).
    An evaluation's trials fill sets one after the other, set s from the variations of seed + s, so
    ``--trials=150`` runs the protocol five times, on the initial positions of seeds seed .. seed + 4."""

    follow_defaults: tuple[tuple[str, float | bool], ...] = ()
    """The task's gains for clipft's follow controller (``ControllerConfig.follow``, not the paper's), used
    in place of ``controller_defaults``' where a suite with follow on leaves the controller at its defaults."""

    success_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Where the success rule measures from, relative to the object position (faucet-open: MetaWorld
    compares the handle's end plus (-0.04, 0, 0.03) with the target); zero for every other task."""

    def controller_overrides(self, follow: bool = False) -> dict[str, float | bool]:
        """The task's own gains: the paper's, or with ``follow`` those tuned for the follow controller."""
        return dict(self.controller_defaults) | (dict(self.follow_defaults) if follow else {})

    def success_distance_of(self, handle_to_target: tuple[float, float, float]) -> float:
        """The paper's success distance: the norm of the offset (less ``success_offset``) along ``success_axes``."""
        return sum((handle_to_target[axis] - self.success_offset[axis]) ** 2 for axis in self.success_axes) ** 0.5


def _paper_task(
    name: str, reverse: str, t1: str, t2: str, distance: float, axes: tuple[int, ...], steps: int
) -> TaskSpec:
    def policy_class(short_name: str) -> str:
        words = "".join(word.capitalize() for word in short_name.split("-"))
        return f"Sawyer{words}V3Policy"

    return TaskSpec(
        name=name,
        env_id=f"{name}-v3",
        t1=t1,
        t2=t2,
        success_distance=distance,
        success_axes=axes,
        episode_steps=steps,
        expert=policy_class(name),
        reverse_expert=policy_class(reverse),
    )


DRAWER_OPEN_TEXT = "open a drawer with a drawer handle"
DRAWER_CLOSE_TEXT = "close a drawer with a drawer handle"
DOOR_OPEN_TEXT = "open a door with a door handle"
DOOR_CLOSE_TEXT = "close a door with a door handle"
WINDOW_OPEN_TEXT = "open a window in the left direction"
WINDOW_CLOSE_TEXT = "close a window in the right direction"

PAPER_TASKS: dict[str, TaskSpec] = {
    task.name: task
    for task in (
        _paper_task("drawer-close", "drawer-open", DRAWER_CLOSE_TEXT, DRAWER_OPEN_TEXT, 0.03, (1,), 1000),
        _paper_task("drawer-open", "drawer-close", DRAWER_OPEN_TEXT, DRAWER_CLOSE_TEXT, 0.03, (1,), 1000),
        _paper_task("door-close", "door-open", DOOR_CLOSE_TEXT, DOOR_OPEN_TEXT, 0.05, (0, 1), 1000),
        _paper_task("door-open", "door-close", DOOR_OPEN_TEXT, DOOR_CLOSE_TEXT, 0.05, (0, 1), 1000),
        _paper_task("window-close", "window-open", WINDOW_CLOSE_TEXT, WINDOW_OPEN_TEXT, 0.05, (0,), 500),
        _paper_task("window-open", "window-close", WINDOW_OPEN_TEXT, WINDOW_CLOSE_TEXT, 0.05, (0,), 500),
    )
}
"""The six tasks of the paper's multitask simulation (section 4), in the paper's order."""


def _metaworld_task(
    name: str,
    t1: str,
    t2: str,
    distance: float,
    axes: tuple[int, ...] = (0, 1, 2),
    reverse: str | None = None,
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
    gains: tuple[tuple[str, float | bool], ...] = (),
) -> TaskSpec:
    """A MetaWorld v3 task beyond the paper's six, with MetaWorld's own success rule written as a
    distance of the object (obs[4:7]) to ``_target_pos`` along ``axes`` (checked equal to
    ``info['success']`` on every step of the scripted experts' episodes) and MetaWorld's 500 steps;
    ``reverse``: the task whose expert moves the object back (its away phase in collection; checked to give
    both directions in plate-slide-side's data), else noisy random exploration; ``gains``: the task's own
    controller gains (as the paper sets c per robot), where a gain study chose them."""
    task = _paper_task(name, reverse or name, t1, t2, distance, axes, 500)
    changes = {"reverse_expert": task.reverse_expert if reverse else None, "success_offset": offset}
    return TaskSpec(**{**task.__dict__, **changes, "controller_defaults": gains})


METAWORLD_TASKS: dict[str, TaskSpec] = {
    task.name: task
    for task in (
        _metaworld_task("box-close", "put a lid on a box", "take a lid off a box", 0.08),
        _metaworld_task("button-press", "press a button from the front", "release a button to the front", 0.02, (1,)),
        _metaworld_task(
            "button-press-topdown", "press a button from the top", "release a button to the top", 0.024, (2,)
        ),
        _metaworld_task(
            "button-press-topdown-wall", "press a button from the top", "release a button to the top", 0.024, (2,)
        ),
        _metaworld_task(
            "button-press-wall", "press a button from the front", "release a button to the front", 0.03, (1,)
        ),
        _metaworld_task(
            "coffee-button",
            "press the button of a coffee machine",
            "release the button of a coffee machine",
            0.02,
            (1,),
        ),
        _metaworld_task(
            "coffee-push", "push a mug under a coffee machine", "push a mug away from a coffee machine", 0.07
        ),
        _metaworld_task("dial-turn", "turn a dial", "turn a dial back", 0.07),
        _metaworld_task(
            "door-lock",
            "lock a door by turning its lock down",
            "unlock a door by turning its lock up",
            0.02,
            (2,),
        ),
        _metaworld_task(
            "door-unlock",
            "unlock a door by turning its lock up",
            "lock a door by turning its lock down",
            0.02,
            (0,),
        ),
        _metaworld_task(
            "faucet-open",
            "open a faucet by turning its handle",
            "close a faucet by turning its handle",
            0.07,
            offset=(-0.04, 0.0, 0.03),
        ),
        _metaworld_task(
            "faucet-close",
            "close a faucet by turning its handle",
            "open a faucet by turning its handle",
            0.07,
        ),
        _metaworld_task("hand-insert", "push a puck into a hole", "push a puck away from a hole", 0.05),
        _metaworld_task("handle-press", "press a handle down", "pull a handle up", 0.02, (2,)),
        _metaworld_task(
            "handle-press-side", "press a handle down from the side", "pull a handle up from the side", 0.02, (2,)
        ),
        _metaworld_task("handle-pull", "pull a handle up", "press a handle down", 0.05, (2,)),
        _metaworld_task(
            "lever-pull", "pull a lever up", "push a lever down", 0.02616
        ),  # MetaWorld: lever angle within pi/24
        _metaworld_task("plate-slide", "slide a plate into a net", "slide a plate out of a net", 0.07),
        _metaworld_task(
            "plate-slide-side",
            "slide a plate sideways into a net",
            "slide a plate sideways out of a net",
            0.07,
            reverse="plate-slide-back-side",
            gains=(("c", 0.05), ("alpha", 0.5)),  # the survey's gain study (docs/results.md)
        ),
        _metaworld_task(
            "plate-slide-back",
            "slide a plate back out of a net",
            "slide a plate into a net",
            0.07,
        ),
        _metaworld_task(
            "plate-slide-back-side",
            "slide a plate sideways out of a net",
            "slide a plate sideways into a net",
            0.07,
            reverse="plate-slide-side",
        ),
        _metaworld_task("push", "push a puck to a goal", "push a puck away from a goal", 0.05),
        _metaworld_task("push-back", "push a puck back to a goal", "push a puck away from a goal", 0.07),
        _metaworld_task("push-wall", "push a puck past a wall to a goal", "push a puck away from a goal", 0.07),
        _metaworld_task("soccer", "kick a ball into a goal", "kick a ball away from a goal", 0.07),
        _metaworld_task(
            "sweep", "sweep a cube to the edge of a table", "sweep a cube away from the edge of a table", 0.05
        ),
        _metaworld_task("sweep-into", "sweep a cube into a hole", "sweep a cube away from a hole", 0.05, (0, 1)),
    )
}
"""MetaWorld v3 tasks beyond the paper's six that a closed gripper can push, press or turn, each with
MetaWorld's own success rule as an object-to-goal distance (docs/results.md, the survey). The other
MetaWorld tasks need a grasp, or judge something other than the object's distance to its goal."""

REARRANGE_TASKS: dict[str, TaskSpec] = {
    "chair-rearrangement": TaskSpec(
        name="chair-rearrangement",
        env_id="chair-rearrangement",
        t1="place a green chair under the table",
        t2="place a green chair away from the table",
        success_distance=0.0,  # the scene's distance is how far outside the table's edge the chair is
        success_axes=(0, 1),
        episode_steps=200,
        expert="clipft:RearrangeExpert",
        reverse_expert="clipft:RearrangeExpert",
        simulator="rearrange",
        # paper 5.2: c = 0.1 (m/s and rad/s); the robot carries the object, so no approach term or stuck escape
        controller_defaults=(("c", 0.1), ("approach", False), ("stuck_escape", False)),
        goal_signal="scalar",
        eval_positions=5,
        eval_trials_per_position=6,
    ),
    "box-rearrangement": TaskSpec(
        name="box-rearrangement",
        env_id="box-rearrangement",
        t1="place a red box next to the yellow box",
        t2="place a red box away from the yellow box",
        success_distance=0.05,
        success_axes=(0, 1),
        episode_steps=50,
        expert="clipft:RearrangeExpert",
        reverse_expert="clipft:RearrangeExpert",
        simulator="rearrange",
        controller_defaults=(("c", 0.02), ("approach", False), ("stuck_escape", False)),
        # follow: 5-cm probes (the speed clamp: read better than 2-cm ones) and 3-cm sign steps along the
        # probe's commanded signs (an axis the yellow box stopped still gets a step; docs/experiments.md)
        follow_defaults=(("c", 0.05), ("alpha", 0.03), ("sign_steps", True)),
        eval_positions=5,
        eval_trials_per_position=6,
    ),
}
"""Simulated twins of the paper's real-robot tasks (section 5, Table 6 texts), clipft's own scenes."""

TASKS: dict[str, TaskSpec] = {**PAPER_TASKS, **METAWORLD_TASKS, **REARRANGE_TASKS}
"""Every task with a name: ``--task all`` selects the paper's six MetaWorld tasks."""


def check_texts(task: str, t1: str, t2: str) -> None:
    """A task's own texts: both non-empty, and different."""
    if not t1.strip() or not t2.strip():
        raise TaskError(f"task {task!r}: --t1 and --t2 must both be non-empty texts")
    if t1.strip() == t2.strip():
        raise TaskError(f"task {task!r}: --t1 and --t2 must differ (got {t1!r} twice)")


def custom_task(env_id: str, t1: str, t2: str, success_distance: float = 0.05, episode_steps: int = 500) -> TaskSpec:
    """A MetaWorld v3 task outside the table, given by its id and two texts.

    Its success distance is the 3D handle-to-target distance; its behaviour policy is the
    task's own scripted expert, reversed by noisy random exploration (no opposite expert).
    """
    if not env_id.endswith("-v3"):
        raise TaskError(f"task {env_id!r}: a task outside the table must be a MetaWorld v3 id ending in '-v3'")
    check_texts(env_id, t1, t2)
    name = env_id[: -len("-v3")]
    words = "".join(word.capitalize() for word in name.split("-"))
    return TaskSpec(
        name=name,
        env_id=env_id,
        t1=t1.strip(),
        t2=t2.strip(),
        success_distance=success_distance,
        success_axes=(0, 1, 2),
        episode_steps=episode_steps,
        expert=f"Sawyer{words}V3Policy",
        reverse_expert=None,
    )


def resolve_tasks(selection: str, t1: str | None = None, t2: str | None = None) -> list[TaskSpec]:
    """Turn ``--task`` (a name, a comma list, ``all``, or a MetaWorld id) into task specs.

    Raises:
        TaskError: an unknown name (the message lists the valid ones), texts given for
            more than one task, or a task outside the table without both texts.
    """
    names = [part.strip() for part in selection.split(",") if part.strip()]
    if not names:
        raise TaskError(f"--task is empty; give one of: all, {', '.join(TASKS)}, or a MetaWorld v3 id with --t1/--t2")
    if names == ["all"]:
        names = list(PAPER_TASKS)
    if len(set(names)) != len(names):
        raise TaskError(f"--task {selection!r} names a task twice")
    texts_given = t1 is not None or t2 is not None
    if texts_given and len(names) != 1:
        raise TaskError("--t1/--t2 define the texts of one task; give a single --task with them")
    tasks = []
    for name in names:
        short = name[: -len("-v3")] if name.endswith("-v3") and name[: -len("-v3")] in TASKS else name
        if short in TASKS and not texts_given:
            tasks.append(TASKS[short])
        elif texts_given:
            if t1 is None or t2 is None:
                raise TaskError(f"task {name!r}: give both --t1 and --t2")
            base = TASKS.get(short)
            if base is not None:  # a task of the table with user texts: keep its success rule
                check_texts(name, t1, t2)
                tasks.append(TaskSpec(**{**base.__dict__, "t1": t1.strip(), "t2": t2.strip()}))
            else:
                tasks.append(custom_task(name if name.endswith("-v3") else f"{name}-v3", t1, t2))
        else:
            raise TaskError(
                f"unknown task {name!r}; valid tasks: all, {', '.join(TASKS)}; "
                "any other MetaWorld v3 task needs its id and texts: --task ID-v3 --t1 TEXT --t2 TEXT"
            )
    return tasks
