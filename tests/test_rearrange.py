"""The simulated twins of the paper's real-robot tasks: scene physics, success rules, the controller's
axes for a wheeled base, the Goal oracle closing the loop, and collection into a LeRobot dataset."""

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
from conftest import Progress

from clipft.control.closed_loop import GoalScorer, NullScorer, run_trials
from clipft.control.controller import ControllerConfig
from clipft.errors import ConfigError
from clipft.sim.metaworld_scene import Variation
from clipft.tasks import PAPER_TASKS, REARRANGE_TASKS, resolve_tasks

pytestmark = pytest.mark.metaworld  # runs MuJoCo

CHAIR = REARRANGE_TASKS["chair-rearrangement"]
BOX = REARRANGE_TASKS["box-rearrangement"]


def scene_of(task, **options):
    from clipft.sim.scenes import make_scene

    return make_scene(task, **options)


def test_task_table_has_the_papers_texts_and_all_stays_the_six_metaworld_tasks():
    assert (CHAIR.t1, CHAIR.t2) == ("place a green chair under the table", "place a green chair away from the table")
    assert (BOX.t1, BOX.t2) == ("place a red box next to the yellow box", "place a red box away from the yellow box")
    assert (CHAIR.episode_steps, BOX.episode_steps, BOX.success_distance) == (200, 50, 0.05)
    assert (CHAIR.controller_overrides()["c"], BOX.controller_overrides()["c"]) == (0.1, 0.02)
    assert [task.name for task in resolve_tasks("all")] == list(PAPER_TASKS)
    assert [task.name for task in resolve_tasks("box-rearrangement,drawer-open")] == [
        "box-rearrangement",
        "drawer-open",
    ]


def test_box_moves_by_its_command_stops_at_the_yellow_box_and_succeeds_next_to_it():
    from clipft.sim.rearrange import BOX_HALF

    scene = scene_of(BOX, image_size=64)
    try:
        start = scene.reset(Variation(0, 0))
        assert scene.success_distance(start) > 0.12  # initial positions are away from the goal
        observation, _ = scene.step(scene.controller_action(np.array([0.01, -0.02, 0.5])))
        np.testing.assert_allclose(observation.object_position - start.object_position, [0.01, -0.02, 0.0], atol=1e-12)
        # the command is clamped to 0.05 m per step
        assert np.allclose(scene.controller_action(np.array([0.3, -0.3])), [1.0, -1.0])
        # drive straight at the yellow box from below: it stops touching the box, at the goal
        state = scene._state
        state.position = state.goal + np.array([0.0, -0.12, 0.0])
        for _ in range(5):
            observation, info = scene.step(np.array([0.0, 1.0, 0.0, 1.0]))
        gap = state.obstacle[1] - observation.object_position[1]
        assert gap == pytest.approx(2 * BOX_HALF)
        assert scene.success_distance(observation) == pytest.approx(0.0, abs=1e-12) and info["success"]
        image = scene.render()
        assert image.shape == (64, 64, 3) and image.dtype == np.uint8 and image.std() > 5
    finally:
        scene.close()


def test_base_is_a_unicycle_and_the_controller_axes_are_the_chairs_displacement_along_and_across_the_heading():
    from clipft.sim.rearrange import CHAIR_AHEAD, TABLE_HALF

    scene = scene_of(CHAIR, image_size=64)
    try:
        scene.reset(Variation(0, 3))
        state = scene._state
        state.position[:] = [2.0, 0.0, 0.0]
        state.heading = math.pi / 2  # facing +y
        scene._sync()
        # 0.5 m/s for 0.2 s straight ahead: 0.1 m along the heading, nothing across
        observation, _ = scene.step(np.array([1.0, 0.0, 0.0, 1.0]))
        np.testing.assert_allclose(observation.object_position[:2], [2.0, 0.1], atol=1e-12)
        np.testing.assert_allclose(observation.control_position, [0.1, 0.0, 0.0], atol=1e-12)
        # turning in place (1 rad/s for 0.2 s) swings the chair, CHAIR_AHEAD in front of the axle, to the left
        observation, _ = scene.step(np.array([0.0, 1.0, 0.0, 1.0]), substeps=4)
        assert state.heading == pytest.approx(math.pi / 2 + 0.2)
        expected = [2.0 - CHAIR_AHEAD * math.sin(0.2), 0.1 - CHAIR_AHEAD * (1 - math.cos(0.2))]
        np.testing.assert_allclose(observation.object_position[:2], expected, atol=1e-12)
        assert observation.control_position[1] == pytest.approx(CHAIR_AHEAD * math.sin(0.2))
        assert observation.control_position[0] == pytest.approx(0.1 - CHAIR_AHEAD * (1 - math.cos(0.2)))
        # success: the chair's position inside the table's edge (distance 0), outside by how far
        inside = dataclass_replace(observation, object_position=np.array([TABLE_HALF[0] - 0.01, 0.0, 0.0]))
        outside = dataclass_replace(
            observation, object_position=np.array([TABLE_HALF[0] + 0.3, TABLE_HALF[1] + 0.4, 0])
        )
        assert scene.success_distance(inside) == 0.0
        assert scene.success_distance(outside) == pytest.approx(0.5)
    finally:
        scene.close()


def dataclass_replace(observation, **changes):
    import dataclasses

    return dataclasses.replace(observation, **changes)


def test_goal_oracle_for_a_base_scores_the_whole_distance_on_every_axis():
    from clipft.control.sim_world import WorldObservation

    observation = WorldObservation(
        robot=np.zeros((1, 3)),
        object=np.array([[1.0, 1.0, 0.0]]),
        target=np.zeros((1, 3)),
        images=None,
        success_distance=np.zeros(1),
        metaworld_success=np.zeros(1, dtype=bool),
    )
    scorer = GoalScorer(scalar=True)
    scorer.reset(observation)
    closer = dataclass_replace(observation, object=np.array([[0.5, 1.0, 0.0]]))
    np.testing.assert_allclose(scorer.signal(closer), [0.75])  # 2.0 - 1.25, one number for both inputs


@pytest.mark.parametrize("task", [CHAIR, BOX], ids=lambda task: task.name)
def test_goal_oracle_closes_the_loop_with_the_tasks_gains_and_no_signal_does_not(task):
    from clipft.control.sim_world import SimWorld
    from clipft.eval.protocol import trial_variation
    from clipft.scorers import ScorerConfig, column_controller

    config = column_controller(ControllerConfig(), ScorerConfig(name="Goal", kind="goal"), task)
    assert (config.c, config.approach, config.stuck_escape) == (task.controller_overrides()["c"], False, False)
    # a suite that sets a gain keeps it
    assert column_controller(ControllerConfig(c=0.3), ScorerConfig(), task).c == 0.3
    variations = [trial_variation(0, trial, task) for trial in range(5)]
    assert [variation.index for variation in variations] == [0, 1, 2, 3, 4]
    assert trial_variation(0, 7, task).index == 2  # 5 initial positions, repeated
    outcome = {}
    for scorer in (GoalScorer(scalar=task.goal_signal == "scalar"), NullScorer()):
        world = SimWorld(task, trials=5, render=False)
        try:
            rngs = [np.random.default_rng([0, trial]) for trial in range(5)]
            records = run_trials(world, scorer, variations, task.episode_steps, task.success_distance, config, rngs)
        finally:
            world.close()
        outcome[type(scorer).__name__] = records
    goal, null = outcome["GoalScorer"], outcome["NullScorer"]
    assert goal.success_any.mean() == 1.0 and null.success_any.mean() <= 0.4
    # the oracle's signal has the sign of the true progress on its random moves (the box: the same
    # distance; the chair's success distance is to the table's edge, its oracle's to the centre)
    assert goal.probe_count.sum() >= 5
    assert goal.probe_agree.sum() / goal.probe_count.sum() >= (1.0 if task is BOX else 0.7)
    assert null.probe_count.sum() == 0  # no signal: nothing to agree or disagree
    # the signals after gradient moves are counted apart from the probes' (the paper's controller ignores them)
    assert goal.gradient_count.sum() >= 5 and null.gradient_count.sum() == 0
    assert goal.gradient_agree.sum() / goal.gradient_count.sum() >= (1.0 if task is BOX else 0.7)


def test_collect_writes_a_lerobot_dataset_of_both_directions(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from clipft.collect.collector import collect
    from clipft.collect.config import CollectConfig
    from clipft.collect.dataset import DatasetMeta
    from clipft.collect.samples import load_samples

    cfg = CollectConfig(task="box-rearrangement", samples=60, output=str(tmp_path / "data"), image_size=64)
    [result] = collect(cfg)
    assert result.complete and result.samples == 60
    samples = load_samples(result.root, ["y", "y_previous", "success"])
    y, before = samples["y"].ravel(), samples["y_previous"].ravel()
    assert (y > before).sum() > 10 and (y < before).sum() > 10  # towards and away from the goal
    assert samples["success"].any() and not samples["success"].all()
    meta = DatasetMeta.read(result.root)
    assert (meta.t1, meta.t2) == (BOX.t1, BOX.t2)
    dataset = LeRobotDataset("clipft/sim-box-rearrangement", root=result.root)
    assert dataset.num_frames == 60 and tuple(dataset[0]["observation.image"].shape) == (3, 64, 64)


def test_the_box_camera_sees_the_whole_workspace_and_over_the_arms_base():
    """Every corner of the red box anywhere in the workspace projects inside corner4's image, and
    the line of sight to the box's lowest front edge passes above the arm's base (the first view,
    (0, -0.22, 0.50) m, looked at the workspace's front row through the base)."""
    from clipft.sim.rearrange import BOX_HALF, BOX_WORKSPACE

    scene = scene_of(BOX, image_size=64)
    try:
        scene.reset(Variation(0, 0))
        camera = scene.data.cam("corner4")
        position, axes = camera.xpos.copy(), camera.xmat.reshape(3, 3)  # columns: camera x, y, z in the world
        half_height = math.tan(math.radians(float(scene.model.cam("corner4").fovy[0])) / 2)
        base = scene.model.geom_bodyid == scene.model.body("arm_base").id  # the base's cylinders
        base_top = float(np.max(scene.model.geom_pos[base, 2] + scene.model.geom_size[base, 1]))
        base_radius = float(np.max(scene.model.geom_size[base, 0]))
    finally:
        scene.close()
    (x0, x1), (y0, y1) = BOX_WORKSPACE
    for x in (x0 - BOX_HALF, x1 + BOX_HALF):
        for y in (y0 - BOX_HALF, y1 + BOX_HALF):
            for z in (0.0, 2 * BOX_HALF):
                local = axes.T @ (np.array([x, y, z]) - position)
                assert local[2] < 0  # in front of the camera, which looks along its -z
                u, v = local[0] / -local[2], local[1] / -local[2]
                assert abs(u) < 0.95 * half_height and abs(v) < 0.95 * half_height, (x, y, z)
    edge = np.array([0.0, y0 - BOX_HALF, 0.0])  # the lowest front edge of a box at the front row, behind the base
    t = (0.0 - position[1]) / (edge[1] - position[1])  # where the sight line crosses the base's axis plane y = 0
    assert abs(position[0]) < base_radius and position[2] + t * (edge[2] - position[2]) > base_top


def test_a_camera_the_scene_lacks_is_an_error_naming_its_cameras():
    with pytest.raises(ValueError, match="corner4, topview"):
        scene_of(BOX, camera="gripperPOV")


def test_the_ppo_baseline_is_refused_on_the_rearrangement_tasks(tmp_path):
    from clipft.baseline.config import PPOConfig
    from clipft.errors import ConfigError
    from clipft.eval.config import EvalConfig, ScorerConfig

    with pytest.raises(ConfigError, match="MetaWorld tasks only, not chair-rearrangement"):
        PPOConfig(tasks="drawer-open,chair-rearrangement").validate()
    policy = tmp_path / "policy.zip"
    policy.write_bytes(b"")
    suite = EvalConfig(tasks="box-rearrangement", scorers=[ScorerConfig(name="PPO", kind="ppo", policy=str(policy))])
    with pytest.raises(ConfigError, match="MetaWorld tasks only, not box-rearrangement"):
        suite.validate()


def test_clipft_commands_keep_the_datasets_cache_copies_out_of_the_users_cache(tmp_path, monkeypatch):
    """Each LeRobotDataset opened copies its parquet files into Hugging Face's datasets cache; clipft's
    commands keep those copies in a temporary folder unless HF_DATASETS_CACHE was set."""
    import datasets.config

    from clipft.cli import main

    user_cache = tmp_path / "user-cache"
    monkeypatch.delenv("HF_DATASETS_CACHE")
    monkeypatch.setattr(datasets.config, "HF_DATASETS_CACHE", user_cache)  # where the copies would go
    output = tmp_path / "data"
    argv = ["collect", "--task=box-rearrangement", "--samples=20", f"--output={output}", "--image_size=32"]
    assert main(argv) == 0  # opens the finished dataset with LeRobotDataset
    assert main(["info", str(output / "box-rearrangement")]) == 0
    private = Path(os.environ["HF_DATASETS_CACHE"])
    assert private != user_cache and any(private.iterdir())  # the copies went to the private folder
    assert not user_cache.exists()
    monkeypatch.setenv("HF_DATASETS_CACHE", str(user_cache))  # a cache the user chose is kept
    from clipft.cli import private_datasets_cache

    assert private_datasets_cache() is None and os.environ["HF_DATASETS_CACHE"] == str(user_cache)


def test_a_longer_run_repeats_the_protocol_on_the_next_seeds_initial_positions_and_random_moves(tmp_path):
    """--trials=60 at seed 0 is the 30-trial protocol at seed 0 and then at seed 1: same starts, same
    random moves, so the same records; results give each set's success and a Wilson interval."""
    from clipft.eval.config import EvalConfig, ScorerConfig
    from clipft.eval.evaluate import evaluate
    from clipft.eval.protocol import trial_rngs, trial_variation

    assert trial_variation(0, 30 + 7, BOX) == trial_variation(1, 7, BOX) != trial_variation(0, 7, BOX)
    assert trial_rngs(0, BOX, "Goal", [37])[0].random() == trial_rngs(1, BOX, "Goal", [7])[0].random()
    assert trial_variation(0, 37, PAPER_TASKS["window-close"]) == Variation.for_episode(0, 37)  # no sets there

    def run(name, **changes):
        suite = EvalConfig(
            tasks="box-rearrangement",
            scorers=[ScorerConfig(name="No signal", kind="none")],
            output=str(tmp_path / name),
            steps=20,
            **changes,
        )
        results = evaluate(suite, progress_factory=Progress())
        records = [json.loads(line) for line in (tmp_path / name / "episodes.jsonl").read_text().splitlines()]
        return results, {row["trial"]: row for row in records}

    long, long_rows = run("long", trials=60, seed=0)
    _, first = run("seed0", trials=30, seed=0)
    _, second = run("seed1", trials=30, seed=1)
    strip = ("trial", "distance")
    for trial in range(30):
        assert {k: v for k, v in long_rows[trial].items() if k not in strip} == {
            k: v for k, v in first[trial].items() if k not in strip
        }
        assert {k: v for k, v in long_rows[30 + trial].items() if k not in strip} == {
            k: v for k, v in second[trial].items() if k not in strip
        }
    entry = long["success"]["box-rearrangement"]["No signal"]
    by_set = entry["success_any_by_set"]
    assert list(by_set) == ["0", "1"]
    assert by_set["0"] == np.mean([row["success_any"] for row in first.values()])
    assert entry["success_any"] == pytest.approx((by_set["0"] + by_set["1"]) / 2)
    low, high = entry["success_any_ci95"]
    assert low <= entry["success_any"] <= high
    table = (tmp_path / "long" / "table.md").read_text()
    assert "per protocol set" in table and "| seed 0 | seed 1 |" in table
    assert "MetaWorld's info" not in table  # no MetaWorld task in the suite


def test_follow_repeats_gradient_moves_in_the_closed_loop_and_the_results_score_their_signal(tmp_path):
    from clipft.eval.config import EvalConfig, ScorerConfig
    from clipft.eval.evaluate import evaluate

    def run(follow):
        suite = EvalConfig(
            tasks="box-rearrangement",
            scorers=[ScorerConfig(name="Goal", kind="goal")],
            output=str(tmp_path / str(follow)),
            trials=5,
            controller=ControllerConfig(follow=follow),
        )
        return evaluate(suite, progress_factory=Progress())["success"]["box-rearrangement"]["Goal"]

    paper, follow = run(False), run(True)
    # the follow column takes the box's follow gains (c 0.05, alpha 0.03, sign steps)
    assert paper["success_any"] == 1.0 and follow["success_any"] >= 0.6
    # the oracle's gradient moves all read right; following them adds moves to that count
    assert paper["gradient_signal_agreement"] == follow["gradient_signal_agreement"] == 1.0
    assert follow["gradient_moves"] > paper["gradient_moves"]
    assert follow["probe_moves"] < paper["probe_moves"]  # repeats replace random moves
    table = (tmp_path / "True" / "table.md").read_text()
    assert "The same for the gradient moves" in table


def test_behaviour_can_start_away_and_overshoot_the_start_so_the_chair_leaves_its_range():
    from clipft.collect.behaviour import BehaviourPolicy
    from clipft.collect.config import BehaviourConfig

    def farthest_beyond_start(**options):  # the most the chair got beyond its start's distance to the table (m)
        scene = scene_of(CHAIR)
        config = BehaviourConfig(end_tolerance=0.03, end_dwell_steps=1, **options)
        policy = BehaviourPolicy(CHAIR, np.random.default_rng(0), config)
        beyond = []
        for episode in range(4):
            observation = scene.reset(Variation.for_episode(5000, episode))
            policy.reset(observation)
            start = np.linalg.norm(observation.object_position[:2])
            farthest = start
            for _ in range(30):
                observation, _info = scene.step(policy.act(observation))
                farthest = max(farthest, np.linalg.norm(observation.object_position[:2]))
            beyond.append(farthest - start)
        scene.close()
        return np.array(beyond)

    assert farthest_beyond_start().max() < 0.25  # towards the table first, back at most near the start
    overshooting = farthest_beyond_start(start_away=1.0, away_overshoot=1.0)
    assert overshooting.mean() > 0.6 and overshooting.max() > 0.9
    with pytest.raises(ConfigError, match="start_away must be a probability"):
        BehaviourConfig(start_away=1.5).validate()
    with pytest.raises(ConfigError, match="away_overshoot must be >= 0"):
        BehaviourConfig(away_overshoot=-0.1).validate()


def test_a_column_can_run_on_some_of_the_suites_tasks_and_its_other_cells_are_blank(tmp_path):
    from clipft.errors import ConfigError
    from clipft.eval.config import EvalConfig, ScorerConfig
    from clipft.eval.evaluate import evaluate
    from clipft.eval.moves import MovesConfig

    suite = EvalConfig(
        tasks="chair-rearrangement,box-rearrangement",
        scorers=[
            ScorerConfig(name="No signal", kind="none"),
            ScorerConfig(name="Goal", kind="goal", tasks="box-rearrangement"),
        ],
        output=str(tmp_path / "run"),
        trials=3,
        steps=10,
    )
    results = evaluate(suite, progress_factory=Progress())
    assert results["complete"]
    assert {task: sorted(row) for task, row in results["success"].items()} == {
        "chair-rearrangement": ["No signal"],
        "box-rearrangement": ["Goal", "No signal"],
    }
    assert len((tmp_path / "run" / "episodes.jsonl").read_text().splitlines()) == 9
    assert "| chair-rearrangement | 0.00 (0.00-0.56) | - |" in (tmp_path / "run" / "table.md").read_text()
    bad = EvalConfig(tasks="box-rearrangement", scorers=[ScorerConfig(name="Goal", kind="goal", tasks="chair")])
    with pytest.raises(ConfigError, match="names tasks the suite does not run \\(chair\\); give some of: box"):
        bad.validate()
    with pytest.raises(ConfigError, match="tasks 'box-rearrangement' is for clipft eval's columns"):
        MovesConfig(task="box-rearrangement", scorers=suite.scorers[1:], output=str(tmp_path / "moves")).validate()


def test_the_chairs_view_check_and_one_label_for_the_frames_out_of_view(tmp_path):
    from clipft.collect.collector import collect
    from clipft.collect.config import BehaviourConfig, CollectConfig
    from clipft.collect.samples import load_samples
    from clipft.sim.camera_view import points_in_view
    from clipft.train.config import DataConfig
    from clipft.train.data import load_task_frames

    inside = points_in_view(CHAIR, "corner4", 224, np.array([[0.0, 0.0, 0.3], [6.0, -6.0, 0.3], [0.0, -20.0, 0.3]]))
    assert inside.tolist() == [True, False, False]  # the table's centre; far off to the side; behind the camera
    full = points_in_view(CHAIR, "corner4", 224, np.array([[0.0, 0.0, 0.3]]))
    assert not points_in_view(CHAIR, "corner4", 224, np.array([[0.0, 0.0, 0.3]]), crop=[0, 0, 20, 20])[0] and full[0]
    behaviour = BehaviourConfig(end_tolerance=0.03, end_dwell_steps=1, start_away=1.0, away_overshoot=1.0)
    cfg = CollectConfig(
        task="chair-rearrangement", samples=60, output=str(tmp_path), image_size=32, seed=5000, behaviour=behaviour
    )
    [result] = collect(cfg)
    position = load_samples(result.root, ["object_position"])["object_position"]
    out = ~points_in_view(CHAIR, "corner4", 32, position)
    assert 0 < out.sum() < len(out)  # the chair left the view on some frames
    plain = load_task_frames([str(result.root)], 16)[0].y.numpy()
    [frames] = load_task_frames([str(result.root)], 16, out_of_view_label=True)
    labelled = frames.y.numpy()
    assert (labelled[out] == plain.min()).all() and (labelled[~out] == plain[~out]).all()
    with pytest.raises(ConfigError, match="set data.pair_margin > 0"):
        DataConfig(datasets=["d"], out_of_view_label=True).validate()
    DataConfig(datasets=["d"], out_of_view_label=True, pair_margin=0.001).validate()
