"""Collector logic without the simulator: thresholding, scheduling, stop handling."""

import os
import signal

import numpy as np
import pytest
from conftest import FakeScene, FixedPolicy

from clipft.collect.config import CollectConfig
from clipft.collect.episodes import rollout
from clipft.collect.parallel import plan_jobs, rollout_units, shard_target
from clipft.collect.resume import episode_schedule
from clipft.interrupt import StopRequest
from clipft.tasks import PAPER_TASKS


def collect_frames(positions, threshold, steps=None):
    cfg = CollectConfig(threshold=threshold, episode_steps=steps or len(positions) - 1)
    scene = FakeScene(positions)
    return list(rollout(scene, FixedPolicy(), PAPER_TASKS["drawer-open"], cfg, 0, StopRequest()))


def test_threshold_keeps_exactly_the_steps_whose_y_changed_enough():
    positions = [0.30, 0.30, 0.2995, 0.29, 0.29, 0.2895, 0.31, 0.3105]
    frames = collect_frames(positions, threshold=0.001)
    y = -np.abs(np.array(positions))
    expected_steps = [k for k in range(1, len(positions)) if abs(y[k] - y[k - 1]) > 0.001]
    assert [int(frame["rollout_step"][0]) for frame in frames] == expected_steps == [3, 6]
    for frame in frames:
        k = int(frame["rollout_step"][0])
        assert frame["y"][0] == pytest.approx(y[k])
        assert frame["y_previous"][0] == pytest.approx(y[k - 1])
        assert abs(frame["y"][0] - frame["y_previous"][0]) > 0.001
        assert frame["observation.image"][0, 0, 0] == k  # the image is rendered at step k, not k-1


def test_threshold_is_strict_and_symmetric():
    # moves of exactly delta are dropped (binary fractions: no rounding); both directions are kept
    positions = [0.5, 0.4375, 0.375, 0.5, 0.625]
    frames = collect_frames(positions, threshold=0.0625)
    assert [int(frame["rollout_step"][0]) for frame in frames] == [3, 4]
    frames = collect_frames(positions, threshold=0.03)
    directions = np.sign([frame["y"][0] - frame["y_previous"][0] for frame in frames])
    assert set(directions) == {1.0, -1.0}


def test_frames_carry_positions_success_and_text():
    frames = collect_frames([0.2, 0.1, 0.02], threshold=0.001)
    last = frames[-1]
    assert last["task"] == PAPER_TASKS["drawer-open"].t1
    assert last["success_distance"][0] == pytest.approx(0.02)
    assert bool(last["success"][0]) is True  # 0.02 <= drawer tolerance 0.03
    assert bool(frames[0]["success"][0]) is False
    assert last["object_position"].dtype == np.float32 and last["object_position"].shape == (3,)


def test_a_stored_frame_carries_the_simulators_success_of_its_own_step():
    frames = collect_frames([0.2, 0.1, 0.005, 0.1], threshold=0.001)
    assert [bool(frame["metaworld_success"][0]) for frame in frames] == [False, True, False]


def test_stop_request_ends_a_rollout_at_the_next_step():
    stop = StopRequest()
    cfg = CollectConfig(threshold=0.001, episode_steps=5)
    frames = rollout(FakeScene([0.0, 0.1, 0.2, 0.3, 0.4, 0.5]), FixedPolicy(), PAPER_TASKS["drawer-open"], cfg, 0, stop)
    first = next(frames)
    stop.event.set()
    assert int(first["rollout_step"][0]) == 1
    assert list(frames) == []


def test_signals_set_the_stop_flag_and_handlers_are_restored():
    before = signal.getsignal(signal.SIGTERM)
    with StopRequest() as stop:
        assert not stop
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop
    assert signal.getsignal(signal.SIGTERM) is before


def take(iterator, count):
    return [next(iterator) for _ in range(count)]


def test_schedule_starts_after_used_rollouts_and_never_overlaps():
    used = {0, 1, 2, 7}
    workers = [take(episode_schedule(used, (0, 1), worker, 3), 20) for worker in range(3)]
    everything = [episode for schedule in workers for episode in schedule]
    assert len(set(everything)) == len(everything)
    assert min(everything) == 8


def test_schedule_splits_over_machines_and_workers():
    seen = []
    for shard in range(3):
        for worker in range(2):
            episodes = take(episode_schedule(set(), (shard, 3), worker, 2), 10)
            assert all(episode % 3 == shard for episode in episodes)
            seen += episodes
    assert len(set(seen)) == len(seen)
    assert set(range(30)) <= set(seen)


@pytest.mark.parametrize("total, count", [(10, 3), (7, 7), (5, 8), (16667, 2)])
def test_shard_targets_add_up(total, count):
    parts = [shard_target(total, index, count) for index in range(count)]
    assert sum(parts) == total
    assert max(parts) - min(parts) <= 1


def planned(tasks, workers, samples, tmp_path):
    cfg = CollectConfig(task=tasks, workers=workers, output=str(tmp_path))
    targets = {task.name: samples[index] for index, task in enumerate(cfg.tasks())}
    jobs = plan_jobs(cfg.tasks(), cfg, targets)
    return [[(job.task.name, job.target, job.whole) for job in worker_jobs] for worker_jobs in jobs]


def test_whole_tasks_go_to_one_worker_each_and_only_the_rest_is_split(tmp_path):
    six = planned("all", 2, [100] * 6, tmp_path)  # the paper's six tasks on two workers: nothing to merge
    assert [len(jobs) for jobs in six] == [3, 3] and all(whole for jobs in six for _, _, whole in jobs)
    assert sorted(name for jobs in six for name, _, _ in jobs) == sorted(PAPER_TASKS)
    three = planned("drawer-close,door-open,window-open", 2, [100, 100, 100], tmp_path)
    assert three == [  # the split task first: its shards merge while the workers collect the others
        [("drawer-close", 50, False), ("door-open", 100, True)],
        [("drawer-close", 50, False), ("window-open", 100, True)],
    ]
    assert planned("drawer-close,door-open,window-open", 2, [10, 10, 5000], tmp_path)[0] == [
        ("window-open", 2500, False),  # the largest is split, not left to one worker
        ("drawer-close", 10, True),
    ]
    assert planned("door-open", 2, [101], tmp_path) == [[("door-open", 51, False)], [("door-open", 50, False)]]
    assert (
        planned("drawer-close,door-open", 3, [90, 90], tmp_path)
        == [[("drawer-close", 30, False), ("door-open", 30, False)]] * 3
    )


def test_the_largest_whole_tasks_go_first_to_the_least_loaded_worker(tmp_path):
    jobs = planned("drawer-close,drawer-open,door-close,door-open", 2, [10, 40, 30, 20], tmp_path)
    assert jobs == [
        [("drawer-close", 10, True), ("drawer-open", 40, True)],
        [("door-close", 30, True), ("door-open", 20, True)],
    ]


def test_image_statistics_use_evenly_spaced_frames_and_are_restored(monkeypatch):
    import lerobot.datasets.dataset_writer as dataset_writer

    from clipft.collect.writer import sampled_image_statistics

    seen = {}

    def recorder(episode_data, features):
        seen.update(episode_data)
        return {}

    monkeypatch.setattr(dataset_writer, "compute_episode_stats", recorder)
    features = {"observation.image": {"dtype": "image"}, "y": {"dtype": "float32"}}
    paths = [f"frame-{index}.png" for index in range(100)]
    values = np.arange(100.0)
    with sampled_image_statistics(5):
        dataset_writer.compute_episode_stats({"observation.image": paths, "y": values}, features)
    assert seen["observation.image"] == ["frame-0.png", "frame-25.png", "frame-50.png", "frame-74.png", "frame-99.png"]
    assert seen["y"] is values
    assert dataset_writer.compute_episode_stats is recorder


def test_collection_units_are_the_fewest_rollouts_the_tasks_need():
    assert rollout_units([260], 300) == 1  # fits in one rollout: one process
    assert rollout_units([301], 300) == 2
    assert rollout_units([150] * 6, 300) == 6
    assert rollout_units([0, -4], 300) == 0  # complete (or over) already


def test_batched_image_embedding_gives_lerobots_table_and_is_restored(tmp_path):
    import lerobot.datasets.dataset_writer as dataset_writer
    from lerobot.datasets.feature_utils import get_hf_features_from_features
    from lerobot.datasets.io_utils import embed_images
    from PIL import Image

    import datasets
    from clipft.collect.dataset import IMAGE_KEY, dataset_features
    from clipft.collect.writer import batched_image_embedding

    features = get_hf_features_from_features(dataset_features(8))
    rng = np.random.default_rng(0)
    paths = []
    for index in range(5):
        paths.append(str(tmp_path / f"frame-{index}.png"))
        Image.fromarray(rng.integers(0, 255, (8, 8, 3), dtype=np.uint8)).save(paths[-1])
    columns = {
        key: [[0.5] * feature.length] * 5 if isinstance(feature, datasets.List) else [1] * 5
        for key, feature in features.items()
    }
    columns[IMAGE_KEY] = paths

    def episode():
        return datasets.Dataset.from_dict(columns, features=features, split="train")

    expected = embed_images(episode()).with_format("arrow")[:]
    with batched_image_embedding():
        assert dataset_writer.embed_images is not embed_images
        table = dataset_writer.embed_images(episode()).with_format("arrow")[:]
    assert dataset_writer.embed_images is embed_images
    assert table.equals(expected)
    assert table.column(IMAGE_KEY)[0]["bytes"].as_py() == open(paths[0], "rb").read()


def test_background_merges_return_at_once_wait_at_the_end_and_surface_a_failure():
    import threading

    from clipft.collect.parallel import BackgroundMerges

    release, merged = threading.Event(), []
    merges = BackgroundMerges()
    merges.submit(lambda: (release.wait(5), merged.append("first")))
    merges.submit(lambda: merged.append("second"))
    assert merged == []  # both queued while the first one runs: the caller goes on reading progress
    release.set()
    merges.wait()
    assert merged == ["first", "second"]

    failing = BackgroundMerges()
    failing.submit(lambda: 1 / 0)
    failing.wait()
    with pytest.raises(ZeroDivisionError):
        failing.submit(lambda: None)  # the next task's merge reports the failed one
