"""The task table against the paper (Table 3, section 4.1-4.2) and task selection."""

import pytest

from clipft.errors import TaskError
from clipft.tasks import PAPER_TASKS, resolve_tasks

PAPER_TABLE_3 = {
    "drawer-close": ("close a drawer with a drawer handle", "open a drawer with a drawer handle"),
    "drawer-open": ("open a drawer with a drawer handle", "close a drawer with a drawer handle"),
    "door-close": ("close a door with a door handle", "open a door with a door handle"),
    "door-open": ("open a door with a door handle", "close a door with a door handle"),
    "window-close": ("close a window in the right direction", "open a window in the left direction"),
    "window-open": ("open a window in the left direction", "close a window in the right direction"),
}


def test_six_paper_tasks_with_verbatim_texts():
    assert list(PAPER_TASKS) == list(PAPER_TABLE_3)
    for name, (t1, t2) in PAPER_TABLE_3.items():
        task = PAPER_TASKS[name]
        assert (task.t1, task.t2) == (t1, t2)
        assert task.env_id == f"{name}-v3"


def test_success_rules_and_episode_lengths():
    distances = {name: task.success_distance for name, task in PAPER_TASKS.items()}
    assert distances == {
        "drawer-close": 0.03,
        "drawer-open": 0.03,
        "door-close": 0.05,
        "door-open": 0.05,
        "window-close": 0.05,
        "window-open": 0.05,
    }
    steps = {name: task.episode_steps for name, task in PAPER_TASKS.items()}
    assert steps == {
        "drawer-close": 1000,
        "drawer-open": 1000,
        "door-close": 1000,
        "door-open": 1000,
        "window-close": 500,
        "window-open": 500,
    }


def test_success_distance_is_measured_along_the_handle_motion():
    drawer, door, window = PAPER_TASKS["drawer-open"], PAPER_TASKS["door-open"], PAPER_TASKS["window-open"]
    offset = (0.03, 0.04, 0.05)  # the constant off-axis offsets (drawer z, window y) must not count
    assert drawer.success_distance_of(offset) == pytest.approx(0.04)
    assert window.success_distance_of(offset) == pytest.approx(0.03)
    assert door.success_distance_of(offset) == pytest.approx(0.05)


def test_experts_pair_opposite_tasks():
    for name, task in PAPER_TASKS.items():
        opposite = name.replace("open", "OPEN").replace("close", "open").replace("OPEN", "close")
        assert task.reverse_expert == PAPER_TASKS[opposite].expert
        assert task.t1 == PAPER_TASKS[opposite].t2


def test_resolve_all_list_and_v3_ids():
    assert [task.name for task in resolve_tasks("all")] == list(PAPER_TASKS)
    assert [task.name for task in resolve_tasks("drawer-open, door-close")] == ["drawer-open", "door-close"]
    assert resolve_tasks("window-open-v3")[0] is PAPER_TASKS["window-open"]


def test_unknown_task_lists_the_valid_ones():
    with pytest.raises(TaskError) as error:
        resolve_tasks("drawer-opne")
    message = str(error.value)
    assert "drawer-opne" in message
    for name in PAPER_TASKS:
        assert name in message
    assert "--t1" in message


@pytest.mark.parametrize(
    "selection, t1, t2, expected",
    [
        ("", None, None, "empty"),
        ("drawer-open,drawer-open", None, None, "twice"),
        ("drawer-open,door-open", "a", "b", "single --task"),
        ("pick-place-v3", "pick", None, "both --t1 and --t2"),
        ("pick-place-v3", "same", "same", "must differ"),
        ("button-press", "same", "same", "must differ"),
        ("pick-place", "pick", "release", None),
    ],
)
def test_task_selection_errors(selection, t1, t2, expected):
    if expected is None:
        task = resolve_tasks(selection, t1, t2)[0]
        assert (task.env_id, task.t1, task.t2, task.success_axes) == ("pick-place-v3", "pick", "release", (0, 1, 2))
        assert task.reverse_expert is None
        return
    with pytest.raises(TaskError, match=expected):
        resolve_tasks(selection, t1, t2)


def test_paper_task_with_own_texts_keeps_its_success_rule():
    task = resolve_tasks("drawer-open", "pull the drawer", "push the drawer")[0]
    assert (task.t1, task.t2) == ("pull the drawer", "push the drawer")
    assert task.success_axes == (1,) and task.success_distance == 0.03


def test_metaworld_tasks_beyond_the_papers_measure_from_their_offset_and_resolve_by_name():
    from clipft.tasks import METAWORLD_TASKS

    faucet, button = METAWORLD_TASKS["faucet-open"], METAWORLD_TASKS["button-press"]
    assert faucet.success_distance_of((-0.04, 0.0, 0.03)) == pytest.approx(0.0)  # MetaWorld's handle-end offset
    assert button.success_distance_of((0.5, 0.01, 0.5)) == pytest.approx(0.01)  # along y only
    assert [task.name for task in resolve_tasks("push,lever-pull-v3")] == ["push", "lever-pull"]
    assert not set(METAWORLD_TASKS) & set(PAPER_TASKS)
    for task in METAWORLD_TASKS.values():
        assert task.t1 != task.t2 and task.episode_steps == 500 and task.expert.endswith("V3Policy")


@pytest.mark.metaworld
@pytest.mark.parametrize(
    "name", ["faucet-open", "button-press", "lever-pull", "sweep-into", "plate-slide-side", "door-lock"]
)
def test_metaworld_success_rules_of_the_table_agree_with_info_success_on_the_experts_steps(name):
    """The table writes MetaWorld's success as a distance rule: it must say what info['success'] says."""
    import numpy as np

    from clipft.collect.behaviour import _load_policy
    from clipft.sim.metaworld_scene import MetaWorldScene, Variation
    from clipft.tasks import METAWORLD_TASKS

    task = METAWORLD_TASKS[name]
    scene, expert = MetaWorldScene(task), _load_policy(task.expert, task)
    agree, successes = [], 0
    try:
        for index in (0, 1):
            observation = scene.reset(Variation(0, index))
            for _ in range(150):
                observation, info = scene.step(np.asarray(expert.get_action(observation.raw)))
                ours = scene.success_distance(observation) <= task.success_distance
                agree.append(ours == bool(info["success"]))
                successes += ours
    finally:
        scene.close()
    assert all(agree) and successes > 0
