"""The randomized controller: each term against hand-computed values, and a fake world."""

import numpy as np
import pytest

from clipft.control.controller import ControllerConfig, RandomizedController, goal_signal


def controller(**changes) -> RandomizedController:
    config = ControllerConfig(**changes)
    return RandomizedController(config, trials=1, rng=np.random.default_rng(0))


def test_odd_steps_are_random_moves_of_amplitude_c():
    control = controller(approach=False)
    control.reset(np.zeros((1, 3)), np.zeros((1, 3)))
    command = control.step(np.zeros(1), np.zeros((1, 3)), np.zeros((1, 3)))
    assert set(np.abs(command).ravel()) == {0.2}


def test_even_step_is_rmsprop_of_the_clipped_gradient():
    control = controller(approach=False)
    control.reset(np.zeros((1, 3)), np.zeros((1, 3)))
    control.step(np.zeros(1), np.zeros((1, 3)), np.zeros((1, 3)))  # t = 1: random
    robot = np.array([[0.002, -0.004, 0.001]])
    command = control.step(np.array([0.001]), robot, np.zeros((1, 3)))  # t = 2: gradient
    dv = np.clip(0.001 / robot[0], [-1.0, -1.0, -0.1], [1.0, 1.0, 0.1])  # [0.5, -0.25, 0.1 (clipped from 1.0)]
    np.testing.assert_allclose(control.last_dv[0], dv)
    v = 0.5 * 0 + 0.5 * dv**2
    np.testing.assert_allclose(command[0], 1.0 * dv / (np.sqrt(v) + 1e-8))
    np.testing.assert_allclose(control.v[0], v)


def test_sign_steps_move_alpha_along_the_probes_signs_even_on_a_blocked_axis():
    control = controller(approach=False, sign_steps=True, alpha=0.04)
    control.reset(np.zeros((1, 3)), np.zeros((1, 3)))
    probe = control.step(np.zeros(1), np.zeros((1, 3)), np.zeros((1, 3)))  # t = 1: random, +-0.2 per axis
    robot = np.array([[0.2 * np.sign(probe[0, 0]), 0.0, 0.0]])  # y and z stopped at contact
    command = control.step(np.array([1e-6]), robot, np.zeros((1, 3)))  # t = 2: a tiny positive signal
    np.testing.assert_allclose(command[0], 0.04 * np.sign(probe[0]))
    np.testing.assert_allclose(control.v[0], 0.0)  # RMSprop's average is not used
    control.step(np.zeros(1), robot, np.zeros((1, 3)))  # t = 3: random
    probe = control.last_command[0].copy()
    command = control.step(np.array([-0.3]), robot, np.zeros((1, 3)))  # t = 4: the probe hurt: back
    np.testing.assert_allclose(command[0], -0.04 * np.sign(probe))


def test_no_move_gives_no_gradient():
    control = controller(approach=False)
    control.reset(np.zeros((1, 3)), np.zeros((1, 3)))
    control.step(np.zeros(1), np.zeros((1, 3)), np.zeros((1, 3)))
    control.step(np.array([0.3]), np.array([[0.0, 0.01, 0.0]]), np.zeros((1, 3)))
    # only y moved: dV_y = 0.3 / 0.01 = 30, clipped to lambda_y = 1; x and z have no gradient
    assert control.last_dv[0].tolist() == [0.0, 1.0, 0.0]


def test_approach_term_pulls_the_robot_to_the_object():
    control = controller()
    obj = np.array([[0.1, 0.0, 0.0]])
    control.reset(np.zeros((1, 3)), obj)
    control.step(np.zeros(1), np.zeros((1, 3)), obj)
    robot = np.array([[0.01, 0.0, 0.0]])  # moved 1 cm towards the object along x
    control.step(np.zeros(1), robot, obj)
    expected = -((0.1 - 0.01) ** 2 - 0.1**2) / 0.01  # = +0.19: keep moving towards the object
    assert control.last_dv[0, 0] == pytest.approx(expected)


def test_stuck_escape_aims_above_the_object():
    control = controller(stuck_window=3)
    obj = np.array([[0.0, 0.0, 0.0]])
    robot = np.array([[0.0, 0.0, 0.0]])
    control.reset(robot, obj)
    for _ in range(3):
        control.step(np.zeros(1), robot, obj)
    assert bool(control.stuck[0])
    far = controller(stuck_window=3)
    far.reset(robot, obj)
    moved = obj + np.array([[0.1, 0.0, 0.0]])  # the object has left its start: not stuck
    for _ in range(3):
        far.step(np.zeros(1), robot, moved)
    assert not bool(far.stuck[0])


def test_goal_signal_rewards_moves_towards_the_target():
    target = np.array([[0.0, 0.0, 0.0]])
    signal = goal_signal(target, np.array([[0.1, 0.2, 0.0]]), np.array([[0.2, 0.1, 0.0]]))
    np.testing.assert_allclose(signal, [[0.03, -0.03, 0.0]])


class FakeWorld:
    """A point robot rigidly carrying the object; commands move it by 1 cm per unit."""

    def __init__(self, trials: int, rng: np.random.Generator):
        self.robot = rng.uniform(-0.3, 0.3, (trials, 3))
        self.target = rng.uniform(-0.3, 0.3, (trials, 3))

    def act(self, command: np.ndarray) -> None:
        self.robot = self.robot + 0.01 * np.clip(command, -1, 1)

    def distance(self) -> np.ndarray:
        return np.linalg.norm(self.robot - self.target, axis=1)


def run_fake(sign: float, steps: int = 400, **changes) -> np.ndarray:
    rng = np.random.default_rng(1)
    world = FakeWorld(20, rng)
    control = RandomizedController(
        ControllerConfig(approach=False, stuck_escape=False, limits=[1.0, 1.0, 1.0], **changes), 20, rng
    )
    control.reset(world.robot, world.robot)
    before = world.distance()
    for _ in range(steps):
        now = world.distance()
        signal = sign * np.sign(before - now)  # a scorer that knows whether the last move went towards the goal
        before = now
        world.act(control.step(signal, world.robot, world.robot))
    return world.distance()


def test_fake_world_reaches_the_goal_with_a_known_sign_scorer_and_fails_flipped():
    assert np.all(run_fake(+1.0) < 0.03)
    assert np.all(run_fake(-1.0) > 0.2)


def test_random_sign_keeps_the_signals_size_and_draws_its_sign_from_the_trials_generator():
    def gradient(random_sign: bool, seed: int) -> np.ndarray:
        config = ControllerConfig(approach=False, random_sign=random_sign)
        control = RandomizedController(config, trials=1, rng=[np.random.default_rng(seed)])
        control.reset(np.zeros((1, 3)), np.zeros((1, 3)))
        control.step(np.zeros(1), np.zeros((1, 3)), np.zeros((1, 3)))
        control.step(np.array([0.001]), np.array([[0.01, 0.02, 0.0]]), np.zeros((1, 3)))
        return control.last_dv[0]

    kept = gradient(False, 0)
    flipped = [gradient(True, seed) for seed in range(8)]
    signs = {float(np.sign(dv[0] / kept[0])) for dv in flipped}
    assert signs == {-1.0, 1.0}
    for dv in flipped:
        np.testing.assert_allclose(np.abs(dv), np.abs(kept))
    np.testing.assert_array_equal(gradient(True, 3), gradient(True, 3))
    # with the sign drawn at random, a scorer that knows the way no longer leads the fake world to the goal
    assert np.mean(run_fake(+1.0, random_sign=True) < 0.03) < 0.5


def test_signal_gain_scales_the_scorer_term_only():
    def gradient(gain):
        control = controller(signal_gain=gain)
        obj = np.array([[0.1, 0.0, 0.0]])
        control.reset(np.zeros((1, 3)), obj)
        control.step(np.zeros(1), np.zeros((1, 3)), obj)
        control.step(np.array([0.001]), np.array([[0.01, 0.0, 0.0]]), obj)
        return control.last_dv[0, 0]

    approach = -((0.1 - 0.01) ** 2 - 0.1**2) / 0.01
    assert gradient(0.0) == pytest.approx(approach)
    assert gradient(1.0) == pytest.approx(approach + 0.001 / 0.01)


def test_signal_radius_keeps_the_scorer_term_for_trials_near_the_object_only():
    config = ControllerConfig(approach=False, signal_radius=0.05)
    control = RandomizedController(config, trials=2, rng=np.random.default_rng(0))
    obj = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    start = np.array([[0.03, 0.0, 0.0], [0.2, 0.0, 0.0]])  # trial 0 near the handle, trial 1 far
    control.reset(start, obj)
    control.step(np.zeros(2), start, obj)
    moved = start + 0.01
    control.step(np.array([0.002, 0.002]), moved, obj)
    np.testing.assert_allclose(control.last_dv[0], [0.2, 0.2, 0.1])  # 0.002 / 0.01, z clipped to 0.1
    np.testing.assert_allclose(control.last_dv[1], [0.0, 0.0, 0.0])


def test_one_generator_per_trial_makes_random_moves_independent_of_the_batch():
    def first_moves(trials, rngs):
        control = RandomizedController(ControllerConfig(approach=False), trials=trials, rng=rngs)
        control.reset(np.zeros((trials, 3)), np.zeros((trials, 3)))
        return control.step(np.zeros(trials), np.zeros((trials, 3)), np.zeros((trials, 3)))

    alone = first_moves(1, [np.random.default_rng(7)])
    together = first_moves(2, [np.random.default_rng(3), np.random.default_rng(7)])
    np.testing.assert_array_equal(alone[0], together[1])
    with pytest.raises(ValueError, match="one per trial"):
        first_moves(2, [np.random.default_rng(0)])


def commands(**changes) -> np.ndarray:
    """Eight commands of one trial on a small random signal (dV unclipped), each move 1 cm per unit."""
    control = controller(approach=False, **changes)
    rng = np.random.default_rng(5)
    control.reset(np.zeros((1, 3)), np.zeros((1, 3)))
    out, robot = [], np.zeros((1, 3))
    for _ in range(8):
        command = control.step(1e-4 * rng.normal(size=1), robot, np.zeros((1, 3)))
        robot = robot + 0.01 * command
        out.append(command)
    return np.array(out)


def test_probe_counts_compare_the_signal_sign_with_the_true_progress():
    from clipft.control.closed_loop import probe_counts

    progress = np.array([0.01, 0.01, 0.01, 0.00005, -0.02])  # the 4th moved too little to count
    agree, counted = probe_counts(np.array([0.1, -0.2, 0.0, 0.3, -0.1]), progress)
    assert agree.tolist() == [True, False, False, False, True]
    assert counted.tolist() == [True, True, False, False, True]  # a zero signal has no sign
    per_axis = np.array([[0.1, -0.3, 0.0], [0.2, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [0.1, 0.1, 0.0]])
    agree, counted = probe_counts(per_axis, progress)  # a per-axis signal counts by its sum
    assert agree.tolist() == [False, True, False, False, False]
    assert counted.tolist() == [True, True, False, False, True]


def test_follow_repeats_a_gradient_move_that_read_positive_and_probes_after_one_that_did_not():
    config = ControllerConfig(approach=False, follow=True, c=0.02)
    control = RandomizedController(config, trials=2, rng=[np.random.default_rng(1), np.random.default_rng(2)])
    zero = np.zeros((2, 3))
    control.reset(zero, zero)
    probe = control.step(np.zeros(2), zero, zero)  # t = 1: random for both
    assert control.last_move_random.tolist() == [True, True]
    robot = zero + probe
    gradient = control.step(np.array([0.01, 0.01]), robot, zero)  # t = 2: gradient for both
    assert control.last_move_random.tolist() == [False, False] and not control.last_move_follow.any()
    v_after_gradient = control.v.copy()
    robot = robot + gradient
    # t = 3: trial 0's gradient move read positive (repeat it), trial 1's negative (a random move)
    command = control.step(np.array([0.2, -0.2]), robot, zero)
    np.testing.assert_array_equal(command[0], gradient[0])
    assert set(np.abs(command[1]).round(6)) == {0.02}
    assert control.last_move_follow.tolist() == [True, False]
    assert control.last_move_random.tolist() == [False, True]
    np.testing.assert_array_equal(control.v, v_after_gradient)  # a repeat is no gradient estimate
    robot = robot + command
    # t = 4: trial 0 reads its repeat (negative: a random move now); trial 1 makes its gradient move
    command = control.step(np.array([-0.1, 0.01]), robot, zero)
    assert set(np.abs(command[0]).round(6)) == {0.02}
    assert control.last_move_random.tolist() == [True, False]
    assert (
        control.v[0].tolist() == v_after_gradient[0].tolist() and control.v[1].tolist() != v_after_gradient[1].tolist()
    )


def test_follow_off_is_the_papers_alternation_and_follow_without_random_moves_is_rejected():
    paper = commands()
    assert [set(np.abs(row).round(6).ravel()) == {0.2} for row in paper] == [True, False] * 4
    np.testing.assert_array_equal(commands(follow=False), paper)
    assert not np.allclose(commands(follow=True), paper)
    with pytest.raises(ValueError, match="follow repeats gradient moves"):
        ControllerConfig(follow=True, random_moves=False).validate()


def test_follow_reaches_the_goal_in_the_fake_world_and_fails_flipped():
    def run(sign):  # each trial's smallest distance to its goal (success at any step) and its last
        rng = np.random.default_rng(1)
        world = FakeWorld(20, rng)
        config = ControllerConfig(approach=False, stuck_escape=False, limits=[1.0, 1.0, 1.0], follow=True)
        control = RandomizedController(config, 20, rng)
        control.reset(world.robot, world.robot)
        before = nearest = world.distance()
        for _ in range(400):
            now = world.distance()
            nearest = np.minimum(nearest, now)
            signal = sign * np.sign(before - now)
            before = now
            world.act(control.step(signal, world.robot, world.robot))
        return nearest, world.distance()

    assert np.all(run(+1.0)[0] < 0.02)
    assert np.all(run(-1.0)[1] > 0.2)


def test_probe_one_axis_moves_one_axis_and_steps_along_the_axis_it_probed():
    control = controller(approach=False, probe_one_axis=True)
    control.reset(np.zeros((1, 3)), np.zeros((1, 3)))
    probe = control.step(np.zeros(1), np.zeros((1, 3)), np.zeros((1, 3)))  # t = 1: random, one axis
    assert sorted(np.abs(probe[0]).tolist()) == [0.0, 0.0, 0.2]
    axis = int(np.flatnonzero(probe[0])[0])
    robot = np.full((1, 3), 0.003)  # the arm drifted a little on the axes it was not told to move
    robot[0, axis] = 0.01 * np.sign(probe[0, axis])
    command = control.step(np.array([0.001]), robot, np.zeros((1, 3)))  # t = 2: gradient
    assert np.flatnonzero(command[0]).tolist() == [axis]
    dv = np.clip(0.001 / robot[0, axis], -control.limits[axis], control.limits[axis])
    np.testing.assert_allclose(command[0, axis], dv / (np.sqrt(0.5 * dv**2) + 1e-8))


def test_probe_one_axis_draws_from_each_trials_generator_and_reaches_the_fake_goal():
    def first_moves(trials, rngs):
        control = RandomizedController(ControllerConfig(approach=False, probe_one_axis=True), trials, rngs)
        control.reset(np.zeros((trials, 3)), np.zeros((trials, 3)))
        return control.step(np.zeros(trials), np.zeros((trials, 3)), np.zeros((trials, 3)))

    alone = first_moves(1, [np.random.default_rng(7)])
    together = first_moves(2, [np.random.default_rng(3), np.random.default_rng(7)])
    np.testing.assert_array_equal(alone[0], together[1])
    assert np.count_nonzero(together, axis=1).tolist() == [1, 1]
    assert np.all(run_fake(+1.0, steps=1200, probe_one_axis=True) < 0.03)
    assert np.all(run_fake(-1.0, steps=1200, probe_one_axis=True) > 0.2)
