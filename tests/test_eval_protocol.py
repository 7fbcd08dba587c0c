"""clipft.eval.protocol: a trial's variation and random moves depend on its number, not its batch."""

from clipft.eval.protocol import protocol_set_size, protocol_trial, trial_rngs, trial_variation
from clipft.tasks import PAPER_TASKS, REARRANGE_TASKS

BOX = REARRANGE_TASKS["box-rearrangement"]
DRAWER = PAPER_TASKS["drawer-open"]


def test_protocol_sets_repeat_on_the_next_seeds_and_tasks_without_one_count_on():
    assert protocol_set_size(BOX) == 30 and protocol_set_size(DRAWER) == 0 and protocol_set_size(None) == 0
    assert protocol_trial(0, 37, BOX) == (1, 7) and protocol_trial(2, 29, BOX) == (2, 29)
    assert protocol_trial(0, 37, DRAWER) == (0, 37) and protocol_trial(3, 37) == (3, 37)
    assert trial_variation(0, 37, BOX) == trial_variation(1, 7, BOX)
    assert trial_variation(0, 7, BOX).index == 2  # 5 initial positions
    assert trial_variation(0, 7, DRAWER).index == 7


def test_a_trials_generator_is_the_same_in_any_batch_and_differs_by_column_and_task():
    alone = trial_rngs(0, DRAWER, "Goal", [3])[0].random()
    assert trial_rngs(0, DRAWER, "Goal", [1, 2, 3])[2].random() == alone
    assert trial_rngs(0, "drawer-open", "Goal", [3])[0].random() == alone  # by name or by spec
    assert trial_rngs(0, DRAWER, "tiny", [3])[0].random() != alone
    assert trial_rngs(1, DRAWER, "Goal", [3])[0].random() != alone
