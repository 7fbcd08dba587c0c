"""A short real MetaWorld closed-loop run with the Goal oracle (marked: runs the simulator)."""

import numpy as np
import pytest

from clipft.control.closed_loop import GoalScorer, run_trials
from clipft.control.controller import ControllerConfig
from clipft.control.sim_world import SimWorld
from clipft.sim.metaworld_scene import Variation
from clipft.tasks import PAPER_TASKS

pytestmark = pytest.mark.metaworld


def two_trials(task, scorer, steps, config, **world_options):
    """Trials on variations 0 and 1 of MT1 seed 0, the world closed afterwards."""
    world = SimWorld(task, trials=2, steps=steps, **world_options)
    try:
        return run_trials(
            world,
            scorer,
            [Variation(0, 0), Variation(0, 1)],
            steps,
            task.success_distance,
            config,
            np.random.default_rng(0),
        )
    finally:
        world.close()


@pytest.mark.parametrize("name", ["window-close", "drawer-open"])
def test_goal_oracle_solves_a_task(name):
    task = PAPER_TASKS[name]
    records = two_trials(task, GoalScorer(), task.episode_steps, ControllerConfig(), render=False)
    assert records.distance.shape == (2, task.episode_steps + 1)
    assert records.success_any.all()
    assert records.distance[:, -1].max() < records.distance[:, 0].min()  # it moved the handle to the goal


def test_without_the_stuck_escape_drawer_open_fails():
    """ENVIRONMENT.md: the stuck escape is essential for drawer-open (1.00 -> 0.00 without it)."""
    task = PAPER_TASKS["drawer-open"]
    records = two_trials(task, GoalScorer(), 400, ControllerConfig(stuck_escape=False), render=False)
    assert not records.success_any.any()


def test_clip_scorer_drives_a_short_trial():
    import torch

    from clipft.control.clip_scorer import ClipScorer
    from clipft.models import ModelConfig

    task = PAPER_TASKS["drawer-open"]
    torch.manual_seed(0)
    scorer = ClipScorer(ModelConfig(architecture="clipft-tiny-p16-112"), task.t1, task.t2)
    records = two_trials(task, scorer, 20, ControllerConfig(), image_size=64, render=True)
    assert records.distance.shape == (2, 21) and np.isfinite(records.distance).all()


def test_substeps_hold_the_command_for_that_many_metaworld_steps():
    task = PAPER_TASKS["drawer-open"]
    moved = {}
    for substeps in (1, 4):
        world = SimWorld(task, trials=1, render=False, steps=10, substeps=substeps)
        try:
            start = world.reset([Variation(0, 0)]).robot[0]
            world.act(np.array([[0.0, 0.0, 1.0]]))  # up: nothing in the way
            moved[substeps] = world.observe().robot[0, 2] - start[2]
        finally:
            world.close()
    assert moved[1] > 0 and moved[4] > 2.5 * moved[1]


def test_the_papers_control_step_lets_the_goal_oracle_open_the_door():
    """0.1 s control steps (8 MetaWorld steps): door-open, 0.00 with one MetaWorld step per control step."""
    task = PAPER_TASKS["door-open"]
    records = two_trials(task, GoalScorer(), task.episode_steps, ControllerConfig(), render=False, substeps=8)
    assert records.success_any.any()


def test_substeps_reach_the_state_of_as_many_full_metaworld_steps():
    from clipft.sim.metaworld_scene import MetaWorldScene

    task = PAPER_TASKS["door-open"]
    rng = np.random.default_rng(0)
    actions = np.concatenate([rng.uniform(-1, 1, (6, 3)), np.ones((6, 1))], axis=1)
    ends = []
    for substeps in (1, 4):
        scene = MetaWorldScene(task, max_steps=100)
        try:
            scene.reset(Variation(0, 3))
            for action in actions:
                for _ in range(4 // substeps):
                    observation, _info = scene.step(action, substeps)
            ends.append((observation.robot_position, observation.object_position, scene.env.curr_path_length))
        finally:
            scene.close()
    np.testing.assert_allclose(ends[0][0], ends[1][0], atol=1e-9)
    np.testing.assert_allclose(ends[0][1], ends[1][1], atol=1e-9)
    assert ends[0][2] == ends[1][2] == 24


def test_held_substeps_do_to_the_state_exactly_what_metaworlds_own_calls_do():
    """``_advance_physics`` (the action's clip and scale once, the loop inline) against MetaWorld's
    ``set_xyz_action`` + ``do_simulation`` + sites per step: the same state, bit for bit."""
    from clipft.sim.metaworld_scene import MetaWorldScene

    rng = np.random.default_rng(0)
    fields = ("qpos", "qvel", "qacc_warmstart", "mocap_pos", "mocap_quat", "site_xpos", "ctrl", "cacc")
    for name in ("door-open", "drawer-open"):
        scenes = [MetaWorldScene(PAPER_TASKS[name], max_steps=200) for _ in range(2)]
        try:
            for scene in scenes:
                scene.reset(Variation(0, 3))
            for _ in range(6):
                action = np.append(rng.uniform(-1.5, 1.5, 3), rng.uniform(-1, 1)).astype(np.float32)  # some clipped
                scenes[0]._advance_physics(action, 7)
                env = scenes[1].env
                for _ in range(7):
                    env.set_xyz_action(action[:3])
                    env.do_simulation([action[-1], -action[-1]], n_frames=env.frame_skip)
                    env.curr_path_length += 1
                    for site in env._target_site_config:
                        env._set_pos_site(*site)
            for field in fields:
                np.testing.assert_array_equal(
                    getattr(scenes[0].env.data, field), getattr(scenes[1].env.data, field), err_msg=f"{name} {field}"
                )
            assert scenes[0].env.curr_path_length == scenes[1].env.curr_path_length == 42
        finally:
            for scene in scenes:
                scene.close()


def test_stop_at_success_retires_succeeded_trials_without_changing_the_others():
    task = PAPER_TASKS["drawer-close"]
    variations = [Variation(0, 0), Variation(0, 1), Variation(0, 2)]

    def run(stop_at_success):
        world = SimWorld(task, trials=3, steps=60, render=False)
        steps = np.zeros(3, dtype=int)
        for row, scene in enumerate(world.scenes):
            original = scene.step
            scene.step = lambda action, substeps, row=row, original=original: (
                steps.__setitem__(row, steps[row] + 1) or original(action, substeps)
            )
        rngs = [np.random.default_rng(row) for row in range(3)]
        try:
            records = run_trials(
                world,
                GoalScorer(),
                variations,
                60,
                task.success_distance,
                ControllerConfig(),
                rngs,
                stop_at_success=stop_at_success,
            )
        finally:
            world.close()
        return records, steps

    whole, whole_steps = run(False)
    stopped, stopped_steps = run(True)
    first = {
        row: int(np.argmax(d <= task.success_distance))
        for row, d in enumerate(whole.distance)
        if whole.success_any[row]
    }
    assert len(set(first.values())) > 1  # trials succeed at different steps
    for row in range(3):
        if row in first:  # compared up to its first success; retired after it: not moved, not stepped
            step = first[row]
            np.testing.assert_array_equal(stopped.distance[row, : step + 1], whole.distance[row, : step + 1])
            assert (stopped.distance[row, step:] == stopped.distance[row, step]).all()
            assert stopped_steps[row] == step and whole_steps[row] == 60
        else:  # a trial that never succeeds runs its whole episode, as without stop_at_success
            np.testing.assert_array_equal(stopped.distance[row], whole.distance[row])
            assert stopped_steps[row] == whole_steps[row] == 60
    np.testing.assert_array_equal(stopped.success_any, whole.success_any)
    assert stopped.stopped_at_success
