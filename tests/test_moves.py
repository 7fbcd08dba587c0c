"""Controller moves: finding them, the move signal measure, tie and move pairs in training, recording them."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from clipft.errors import ConfigError
from clipft.train.config import DataConfig
from clipft.train.data import TaskFrames
from clipft.train.moves import find_moves, move_signal_metrics


def move_frames(trials: int = 3, steps: int = 30, seed: int = 0) -> TaskFrames:
    """Synthetic move frames: the robot random-walks towards the object; the object moves only
    on every third step (the others are moves of the arm alone)."""
    rng = np.random.default_rng(seed)
    robot, obj, target, distance, step, episode = [], [], [], [], [], []
    for trial in range(trials):
        hand = np.array([0.3, 0.0, 0.2])
        handle = np.array([0.0, 0.5, 0.1])
        goal = np.array([0.0, 0.3, 0.1])
        for k in range(steps + 1):
            if k:
                hand = hand + rng.choice([-0.01, 0.01], size=3)
                if k % 3 == 0:
                    handle = handle + np.array([0.0, rng.choice([-0.004, 0.004]), 0.0])
            robot.append(hand.copy())
            obj.append(handle.copy())
            target.append(goal)
            distance.append(abs(handle[1] - goal[1]))
            step.append(k)
            episode.append(trial)
    count = len(step)
    return TaskFrames(
        name="drawer-open",
        t1="open",
        t2="close",
        images=torch.zeros((count, 3, 4, 4), dtype=torch.uint8),
        y=-torch.tensor(distance, dtype=torch.float64),
        episodes=torch.tensor(episode),
        columns={
            "robot_position": torch.tensor(np.array(robot)),
            "object_position": torch.tensor(np.array(obj)),
            "target_position": torch.tensor(np.array(target)),
            "success_distance": torch.tensor(distance, dtype=torch.float64)[:, None],
            "rollout_step": torch.tensor(step, dtype=torch.float64)[:, None],
        },
    )


def test_find_moves_pairs_consecutive_steps_of_one_trial_only():
    frames = move_frames(trials=2, steps=5)
    keep = torch.ones(len(frames), dtype=torch.bool)
    keep[3] = False  # a gap in trial 0: steps 2 -> 4 are not one move
    moves = find_moves(frames.subset(keep))
    assert len(moves) == 2 * 5 - 2  # 5 moves per trial, two lost around the gap, none across the trials
    step = frames.subset(keep).columns["rollout_step"][:, 0]
    assert torch.equal(step[moves.after], step[moves.before] + 1)
    assert moves.still.sum() == len(moves) - (np.abs(moves.progress) > 0).sum()


def test_move_signal_metrics_rewards_the_true_sign_and_silence_on_arm_moves():
    moves = find_moves(move_frames())
    still = moves.still
    assert still.any() and (~still).any()
    truth = move_signal_metrics(np.where(still, 0.0, np.sign(moves.progress) * 0.3), moves)
    assert truth["agreement"] == 1.0 and truth["still_abs_median"] == 0.0
    assert truth["progress_correlation"] > 0.99
    flipped = move_signal_metrics(np.where(still, 0.0, -np.sign(moves.progress) * 0.3), moves)
    assert flipped["agreement"] == 0.0 and flipped["progress_correlation"] < -0.99
    noisy = move_signal_metrics(np.where(still, 0.3, np.sign(moves.progress) * 0.3), moves)
    assert noisy["agreement"] == 1.0 and noisy["still_abs_median"] == pytest.approx(0.3)
    assert truth["still_to_moving"] == 0.0 and noisy["still_to_moving"] == pytest.approx(1.0)
    by_size = truth["agreement_by_size"]
    assert sum(count for _, count in by_size.values()) == truth["agreement_moves"]


def test_tie_and_move_pairs_need_move_datasets():
    with pytest.raises(ConfigError, match="move_datasets"):
        DataConfig(datasets=["x"], tie_pairs=8).validate()
    with pytest.raises(ConfigError, match=">= 0"):
        DataConfig(datasets=["x"], move_datasets=["m"], tie_weight=-1).validate()


class SumEncoder(torch.nn.Module):
    """Image features: the mean pixel per channel plus a fixed direction; texts: two fixed vectors."""

    def forward(self, images, tokens):
        features = images.mean(dim=(2, 3))
        return features + torch.tensor([1.0, 0.0, 0.0]), torch.eye(3)[:2], torch.tensor(10.0)


def test_pair_loss_adds_the_weighted_tie_term():
    from clipft.scoring import similarity_difference
    from clipft.train.batches import PairBatch
    from clipft.train.loss import pair_loss

    generator = torch.Generator().manual_seed(0)
    images = torch.rand((12, 3, 2, 2), generator=generator)
    pairs = PairBatch(
        images=images,
        y1=torch.tensor([0.0, 1.0, 0.0, 1.0]),
        y2=torch.tensor([1.0, 0.0, 1.0, 0.0]),
        task_index=torch.zeros(4, dtype=torch.int64),
        first=torch.arange(4),
        second=torch.arange(4, 8),
    )
    rows = torch.tensor([[0, 1]])
    base, _ = pair_loss(SumEncoder(), pairs, None, rows, "cpu", False)
    pairs.tie_task = torch.zeros(2, dtype=torch.int64)
    pairs.tie_first, pairs.tie_second = torch.tensor([8, 9]), torch.tensor([10, 11])
    with_ties, _ = pair_loss(SumEncoder(), pairs, None, rows, "cpu", False, tie_weight=5.0)
    features = SumEncoder()(images, None)[0]
    margin = similarity_difference(features[[10, 11]], features[[8, 9]], torch.eye(3)[:2])
    assert margin.abs().min() > 0
    assert float(with_ties - base) == pytest.approx(5.0 * float(margin.pow(2).mean()), rel=1e-5)
    # graded move pairs among them: each is driven to its own target instead of 0
    pairs.tie_target = torch.tensor([0.0, 0.25], dtype=torch.float64)
    graded, _ = pair_loss(SumEncoder(), pairs, None, rows, "cpu", False, tie_weight=5.0)
    expected = 5.0 * float((margin - pairs.tie_target.float()).pow(2).mean())
    assert float(graded - base) == pytest.approx(expected, rel=1e-5) and float(graded) != float(with_ties)


def indexed_pool_and_pairs():
    """Move frames whose pixels are their frame index, their move pool and a batch of two pairs."""
    from clipft.train.batches import MovePool, PairBatch, _select

    frames = move_frames()
    frames.images = torch.arange(len(frames), dtype=torch.uint8).view(-1, 1, 1, 1).expand(-1, 3, 4, 4).contiguous()
    moves = find_moves(frames)
    pool = MovePool(frames, _select(moves, moves.still), _select(moves, ~moves.still))
    pairs = PairBatch(
        images=torch.zeros((4, 3, 4, 4)),
        y1=torch.zeros(2),
        y2=torch.ones(2),
        task_index=torch.zeros(2, dtype=torch.int64),
        first=torch.tensor([0, 1]),
        second=torch.tensor([2, 3]),
    )
    return frames, moves, pool, pairs


def test_add_moves_appends_move_pairs_and_tie_pairs_with_their_frames():
    from clipft.train.batches import add_moves

    frames, moves, pool, pairs = indexed_pool_and_pairs()
    mean, std = torch.zeros(1, 3, 1, 1), torch.full((1, 3, 1, 1), 255.0)  # normalised = frame index / 255^2
    batch = add_moves(pairs, [pool], 3, 2, torch.Generator().manual_seed(0), mean, std)
    assert len(batch.images) == 4 + 2 * 2 + 2 * 3 and len(batch.y1) == 2 + 2
    index = (batch.images[:, 0, 0, 0] * 255 * 255).round().long()
    # each move pair: its frames are consecutive control steps, labelled with their own y
    for first, second, y1, y2 in zip(batch.first[2:], batch.second[2:], batch.y1[2:], batch.y2[2:], strict=True):
        assert index[second] == index[first] + 1 and (y1, y2) == (frames.y[index[first]], frames.y[index[second]])
    for before, after in zip(batch.tie_first, batch.tie_second, strict=True):
        assert bool(moves.still[(moves.before == index[before]).nonzero().item()])
        assert index[after] == index[before] + 1


def test_graded_move_pairs_join_the_ties_with_gain_times_their_change():
    from clipft.train.batches import add_moves

    frames, moves, pool, pairs = indexed_pool_and_pairs()
    mean, std = torch.zeros(1, 3, 1, 1), torch.full((1, 3, 1, 1), 255.0)
    batch = add_moves(pairs, [pool], 3, 2, torch.Generator().manual_seed(0), mean, std, move_gain=4.0)
    assert len(batch.y1) == 2 and len(batch.images) == 4 + 2 * (2 + 3)  # no move pair in the paper's loss
    index = (batch.images[:, 0, 0, 0] * 255 * 255).round().long()
    before, after = index[batch.tie_first], index[batch.tie_second]
    assert bool((after == before + 1).all())
    expected = 4.0 * (frames.y[after] - frames.y[before])
    moving = torch.tensor([not bool(moves.still[(moves.before == b).nonzero().item()]) for b in before])
    assert moving.tolist() == [True, True, False, False, False]
    torch.testing.assert_close(batch.tie_target[moving], expected[moving])
    assert bool((batch.tie_target[~moving] == 0).all()) and bool((batch.tie_target[moving] != 0).any())


def test_move_gain_needs_move_pairs():
    with pytest.raises(ConfigError, match="move_gain"):
        DataConfig(datasets=["x"], move_datasets=["m"], move_gain=2.0).validate()
    with pytest.raises(ConfigError, match="move_gain"):
        DataConfig(datasets=["x"], move_datasets=["m"], move_pairs=4, move_gain=-1.0).validate()
    DataConfig(datasets=["x"], move_datasets=["m"], move_pairs=4, move_gain=2.0).validate()


@pytest.fixture(scope="module")
def recorded_moves(tmp_path_factory):
    """Two columns (Goal, no signal) x two trials of 6 control steps on drawer-open, at 64 px."""
    from conftest import Progress

    from clipft.eval.moves import MovesConfig, collect_moves

    output = tmp_path_factory.mktemp("moves")
    config = MovesConfig(
        task="drawer-open", trials=2, steps=6, lockstep=2, image_size=64, substeps=2, output=str(output)
    )
    results = collect_moves(config, progress_factory=Progress())
    return config, results


@pytest.mark.metaworld
def test_recorded_moves_are_every_control_step_and_repeat_eval_trials(recorded_moves, tmp_path):
    import dataclasses
    import json

    from conftest import Progress
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from clipft.collect.dataset import DatasetMeta
    from clipft.collect.samples import load_samples
    from clipft.eval.config import EvalConfig, ScorerConfig
    from clipft.eval.evaluate import evaluate

    config, results = recorded_moves
    ((task, root, episodes, complete),) = results
    assert task == "drawer-open" and episodes == 4 and complete
    assert DatasetMeta.read(root).source == "controller"
    dataset = LeRobotDataset("clipft/metaworld-drawer-open", root=root)
    assert dataset.num_episodes == 4 and dataset.num_frames == 4 * 7  # reset + 6 steps per trial
    samples = load_samples(root, ["rollout_episode", "rollout_step", "success_distance"])
    goal_trial0 = samples["rollout_episode"].reshape(-1) == config.episode(0, 0)
    assert samples["rollout_step"].reshape(-1)[goal_trial0].tolist() == list(range(7))
    # the Goal column's trial 0 is the same trial as clipft eval's at the same seed and settings
    suite = EvalConfig(
        tasks="drawer-open",
        trials=1,
        steps=config.steps,
        seed=config.seed,
        image_size=config.image_size,
        substeps=config.substeps,
        output=str(tmp_path / "eval"),
        scorers=[ScorerConfig(name="Goal", kind="goal")],
    )
    evaluate(suite, progress_factory=Progress())
    record = json.loads((tmp_path / "eval" / "episodes.jsonl").read_text().splitlines()[0])
    np.testing.assert_allclose(samples["success_distance"].reshape(-1)[goal_trial0], record["distance"], atol=1e-5)
    # resuming a complete dataset records nothing more; other settings are refused
    from clipft.eval.moves import collect_moves

    again = collect_moves(dataclasses.replace(config, resume=True), progress_factory=Progress())
    assert again[0][2] == 4 and LeRobotDataset("clipft/metaworld-drawer-open", root=root).num_frames == 28
    with pytest.raises(ConfigError, match="steps"):
        collect_moves(dataclasses.replace(config, resume=True, steps=7), progress_factory=Progress())
    with pytest.raises(ConfigError, match="--resume"):
        collect_moves(config, progress_factory=Progress())


@pytest.mark.metaworld
def test_training_on_moves_logs_the_move_measure_and_eval_reports_it(recorded_moves, tmp_path):
    import json

    from conftest import Progress

    from clipft.collect.collector import collect
    from clipft.collect.config import CollectConfig
    from clipft.eval.config import EvalConfig, ScorerConfig
    from clipft.eval.evaluate import evaluate
    from clipft.models import ModelConfig
    from clipft.train.config import TrainConfig
    from clipft.train.trainer import train

    _, ((_, moves, _, _),) = recorded_moves
    collect(
        CollectConfig(task="drawer-open", samples=60, output=str(tmp_path / "data"), image_size=64, episode_steps=150),
        progress_factory=Progress(),
    )
    config = TrainConfig(
        output=str(tmp_path / "run"),
        model=ModelConfig(architecture="clipft-tiny-p16-112"),
        data=DataConfig(
            datasets=[str(tmp_path / "data" / "drawer-open")],
            validation_fraction=0,
            move_datasets=[str(moves)],
            tie_pairs=4,
            validation_moves=[str(moves)],
        ),
        steps=2,
        pairs_per_step=8,
        warmup_steps=1,
        eval_every=1,
        cpu=True,
    )
    result = train(config, progress_factory=Progress())
    assert result.complete and set(result.move_metrics) == {"drawer-open"}
    rows = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert sum("moves/drawer-open/still_abs_median" in row for row in rows) == 2
    with pytest.raises(ConfigError, match="controller"):  # thresholded data are not moves
        config.data.validation_moves = [str(tmp_path / "data" / "drawer-open")]
        config.output = str(tmp_path / "run2")
        train(config, progress_factory=Progress())

    suite = EvalConfig(
        tasks="drawer-open",
        trials=2,
        steps=4,
        image_size=64,
        substeps=2,
        output=str(tmp_path / "eval"),
        scorers=[
            ScorerConfig(name="No signal", kind="none"),
            ScorerConfig(
                name="tiny",
                kind="clip",
                model=ModelConfig(architecture="clipft-tiny-p16-112", pretrained=f"local-dir:{result.export}"),
            ),
            ScorerConfig(
                name="tiny, random sign",
                kind="clip",
                random_sign=True,
                model=ModelConfig(architecture="clipft-tiny-p16-112", pretrained=f"local-dir:{result.export}"),
            ),
        ],
        move_datasets=[str(moves)],
    )
    results = evaluate(suite, progress_factory=Progress())
    measured = results["move_signal"]["drawer-open"]
    assert measured["No signal"]["still_abs_median"] == 0.0 and measured["No signal"]["agreement"] is None
    assert measured["tiny"]["still_abs_median"] > 0.0 and measured["tiny"]["moves"] == 4 * 6
    assert (
        measured["tiny, random sign"] == measured["tiny"]
    )  # its model's measure: the sign is drawn in closed loop only
    table = (tmp_path / "eval" / "table.md").read_text()
    assert "Signal on held-out controller moves" in table and "Median control step of the first success" in table
    for entry in results["success"]["drawer-open"].values():
        assert 0.0 <= entry["success_first_quarter"] <= entry["success_any"]


@pytest.mark.metaworld
def test_stop_at_success_keeps_any_step_figures_and_marks_the_last_step_unmeasured(tmp_path):
    import json

    from conftest import Progress

    from clipft.eval.config import EvalConfig, ScorerConfig
    from clipft.eval.evaluate import evaluate

    def run(name, **changes):
        suite = EvalConfig(
            tasks="drawer-open",
            trials=3,
            lockstep=3,
            image_size=64,
            output=str(tmp_path / name),
            scorers=[ScorerConfig(name="Goal", kind="goal")],
            **changes,
        )
        results = evaluate(suite, progress_factory=Progress())
        lines = (tmp_path / name / "episodes.jsonl").read_text().splitlines()
        return results["success"]["drawer-open"]["Goal"], sorted(
            (json.loads(line) for line in lines), key=lambda r: r["trial"]
        )

    whole, whole_records = run("whole")
    stopped, stopped_records = run("stopped", stop_at_success=True)
    assert whole["success_any"] == stopped["success_any"] == 1.0
    for full, short in zip(whole_records, stopped_records, strict=True):
        assert full["first_success_step"] == short["first_success_step"]
        assert short["success_final"] is None and full["success_final"] is not None
    assert stopped["success_final"] is None and len(stopped_records[0]["distance"]) < len(whole_records[0]["distance"])
    assert "| drawer-open | - |" in (tmp_path / "stopped" / "table.md").read_text()


@pytest.mark.metaworld
def test_a_move_dataset_cut_by_a_kill_resumes_to_the_same_moves(recorded_moves, tmp_path):
    import dataclasses
    import shutil

    from conftest import Progress

    from clipft.collect.samples import load_samples
    from clipft.eval.moves import collect_moves

    config, ((_, root, _, _),) = recorded_moves
    copy = tmp_path / "moves"
    shutil.copytree(root.parent, copy)
    last = sorted((copy / "drawer-open" / "data").glob("chunk-*/file-*.parquet"))[-1]
    last.write_bytes(last.read_bytes()[: last.stat().st_size // 2])  # what kill -9 mid-write leaves
    results = collect_moves(dataclasses.replace(config, output=str(copy), resume=True), progress_factory=Progress())
    assert results[0][2:] == (4, True)
    columns = ["rollout_episode", "rollout_step", "success_distance"]
    expected, actual = load_samples(root, columns), load_samples(copy / "drawer-open", columns)
    order = np.lexsort((actual["rollout_step"].reshape(-1), actual["rollout_episode"].reshape(-1)))
    for column in columns:
        np.testing.assert_array_equal(actual[column][order], expected[column])


def test_tie_pairs_on_a_twin_say_that_its_robot_carries_the_object(monkeypatch):
    from clipft.tasks import REARRANGE_TASKS
    from clipft.train import batches
    from clipft.train.config import TrainConfig

    chair = REARRANGE_TASKS["chair-rearrangement"]
    frames = move_frames()
    frames.name, frames.t1, frames.t2 = chair.name, chair.t1, chair.t2
    frames.columns["object_position"] = frames.columns["robot_position"].clone()  # carried: it moves with the robot
    monkeypatch.setattr(batches, "load_moves", lambda *args, **kwargs: [frames])
    cfg = TrainConfig(output="run", data=DataConfig(datasets=["data"], move_datasets=["moves"], tie_pairs=4))
    with pytest.raises(ConfigError, match="carries its object .*data.tie_pairs=0"):
        batches.move_pools(cfg, [frames], 4, None)
    cfg.data.tie_pairs, cfg.data.move_pairs = 0, 4  # its moves still train as move pairs
    (pool,) = batches.move_pools(cfg, [frames], 4, None)
    assert len(pool.still) == 0 and len(pool.moving) > 0
