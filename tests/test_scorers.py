"""clipft.scorers: the scorer and controller of an eval column or a `clipft run`, built in one place."""

import pytest

from clipft.control.closed_loop import GoalScorer, NullScorer
from clipft.control.controller import ControllerConfig
from clipft.errors import ConfigError
from clipft.scorers import ScorerConfig, build_scorer, check_column_policies, column_controller, load_scorer_models
from clipft.tasks import PAPER_TASKS, REARRANGE_TASKS

CHAIR = REARRANGE_TASKS["chair-rearrangement"]
BOX = REARRANGE_TASKS["box-rearrangement"]


def test_a_follow_column_takes_the_tasks_follow_gains_where_the_suite_left_the_defaults():
    paper, follow = ScorerConfig(name="paper", kind="none"), ScorerConfig(name="follow", kind="none", follow=True)
    box = column_controller(ControllerConfig(), follow, BOX)
    assert (box.follow, box.c, box.alpha, box.sign_steps) == (True, 0.05, 0.03, True)
    assert (
        column_controller(ControllerConfig(), paper, BOX).c,
        column_controller(ControllerConfig(), paper, BOX).alpha,
    ) == (
        0.02,
        1.0,
    )
    chair = column_controller(ControllerConfig(), follow, CHAIR)  # no follow gains of its own: the paper's
    assert (chair.follow, chair.c, chair.alpha) == (True, 0.1, 1.0)
    suite = ControllerConfig(follow=True, c=0.03)  # a suite's own gain is kept
    assert (column_controller(suite, paper, BOX).c, column_controller(suite, paper, BOX).alpha) == (0.03, 0.03)
    off = ScorerConfig(name="off", kind="none", follow=False)  # a column can switch a suite's follow off
    assert (column_controller(ControllerConfig(follow=True), off, BOX).c) == 0.02


def test_goal_and_none_columns_build_their_scorers_and_a_ppo_column_has_none():
    goal = build_scorer(ScorerConfig(name="Oracle", kind="goal"), CHAIR, {})
    assert isinstance(goal, GoalScorer) and goal.name == "Oracle"
    none = build_scorer(ScorerConfig(name="No signal", kind="none"), BOX, {})
    assert isinstance(none, NullScorer) and none.name == "No signal"
    with pytest.raises(ValueError, match="acts with its policy"):
        build_scorer(ScorerConfig(name="PPO", kind="ppo", policy="policy.zip"), BOX, {})
    assert load_scorer_models([ScorerConfig(), ScorerConfig(name="PPO", kind="ppo")]) == {}
    check_column_policies([ScorerConfig(), ScorerConfig(kind="none")], ["drawer-open"], 8)  # no policy to check


def test_a_columns_signal_radius_overrides_and_a_task_without_gains_keeps_the_controller():
    drawer = PAPER_TASKS["drawer-open"]
    suite = ControllerConfig(c=0.3)
    assert column_controller(suite, ScorerConfig(), drawer) == suite
    assert column_controller(suite, ScorerConfig(), None) == suite
    narrowed = column_controller(suite, ScorerConfig(signal_radius=0.07), BOX)
    assert (narrowed.signal_radius, narrowed.c) == (0.07, 0.3)  # the suite's gain beside the column's radius


def test_a_columns_random_sign_overrides_the_suites():
    drawer = PAPER_TASKS["drawer-open"]
    assert column_controller(ControllerConfig(), ScorerConfig(random_sign=True), drawer).random_sign
    assert not column_controller(
        ControllerConfig(random_sign=True), ScorerConfig(random_sign=False), drawer
    ).random_sign
    assert column_controller(ControllerConfig(random_sign=True), ScorerConfig(), drawer).random_sign


def test_a_columns_gains_override_the_suites_and_the_tasks():
    tuned = ScorerConfig(name="tuned", kind="none", follow=True, c=0.04, alpha=0.05, sign_steps=True)
    box = column_controller(ControllerConfig(), tuned, BOX)  # over the box's follow gains (0.05, 0.03)
    assert (box.follow, box.c, box.alpha, box.sign_steps) == (True, 0.04, 0.05, True)
    assert not column_controller(ControllerConfig(), ScorerConfig(), BOX).sign_steps  # the paper's controller
    assert not column_controller(ControllerConfig(), ScorerConfig(follow=True, sign_steps=False), BOX).sign_steps
    assert column_controller(ControllerConfig(c=0.3), ScorerConfig(alpha=0.5), BOX).c == 0.3  # c left: the suite's
    for bad in ({"c": 0.0}, {"alpha": -0.01}):
        with pytest.raises(ConfigError, match="must be > 0"):
            ScorerConfig(name="bad", **bad).validate()


def test_a_goal_column_can_score_with_the_scalar_form_on_a_per_axis_task():
    from types import SimpleNamespace

    import numpy as np

    assert BOX.goal_signal == "per_axis" and CHAIR.goal_signal == "scalar"
    per_axis = build_scorer(ScorerConfig(name="Goal"), BOX, {})
    scalar = build_scorer(ScorerConfig(name="Goal (scalar)", goal_signal="scalar"), BOX, {})
    assert not per_axis.scalar and scalar.scalar
    assert not build_scorer(ScorerConfig(goal_signal="per_axis"), CHAIR, {}).scalar  # and the other way
    before = SimpleNamespace(object=np.zeros((1, 3)), target=np.array([[0.1, 0.1, 0.0]]))
    after = SimpleNamespace(object=np.array([[0.02, -0.01, 0.0]]), target=before.target)
    for scorer in (per_axis, scalar):
        scorer.reset(before)
    # x came 2 cm closer, y went 1 cm away: per axis they differ in sign; the scalar form is their sum
    axes, total = per_axis.signal(after), scalar.signal(after)
    assert axes[0, 0] > 0 > axes[0, 1] and total[0] == pytest.approx(axes[0].sum())
    with pytest.raises(ConfigError, match="goal_signal is for kind goal"):
        ScorerConfig(name="model", kind="clip", goal_signal="scalar").validate()


def test_a_noise_column_draws_its_own_stream_per_trial_and_leaves_the_random_moves_alone():
    import numpy as np

    from clipft.control.closed_loop import NoiseScorer

    noise = build_scorer(ScorerConfig(name="noise 1e-4", kind="noise", sigma=1e-4), PAPER_TASKS["drawer-open"], {})
    assert isinstance(noise, NoiseScorer) and noise.name == "noise 1e-4" and not noise.needs_images

    class Observation:
        robot = np.zeros((3, 3))

    def draws(trials):
        rngs = [np.random.default_rng([0, trial]) for trial in trials]
        noise.seed(rngs, len(trials))
        noise.reset(Observation)
        return np.stack([noise.signal(Observation) for _ in range(200)]), rngs

    values, rngs = draws([0, 1, 2])
    assert abs(values.std() - 1e-4) < 2e-5 and values.shape == (200, 3)
    assert len({float(value) for value in values[0]}) == 3  # one value per trial, independent streams
    assert [rng.random() for rng in rngs] == [np.random.default_rng([0, t]).random() for t in (0, 1, 2)]
    again, _ = draws([2, 1, 0])  # a trial's noise does not depend on its place in the batch
    np.testing.assert_array_equal(again[:, ::-1], values)


def test_a_noise_column_needs_a_positive_sigma_and_sigma_is_for_noise_columns_only():
    with pytest.raises(ConfigError, match="kind noise needs sigma > 0"):
        ScorerConfig(name="n", kind="noise").validate()
    with pytest.raises(ConfigError, match="sigma is for kind noise columns"):
        ScorerConfig(name="g", kind="goal", sigma=1e-3).validate()
    ScorerConfig(name="n", kind="noise", sigma=1e-3).validate()
