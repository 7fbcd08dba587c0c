"""Real MetaWorld collection: datasets that plain lerobot reloads, thresholds, coverage, resume.

Marked ``metaworld`` (deselect with ``-m "not metaworld"``); CI runs them.
"""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest
from conftest import Progress

from clipft.collect.collector import collect
from clipft.collect.config import BehaviourConfig, CollectConfig
from clipft.collect.dataset import DatasetMeta, dataset_features
from clipft.collect.episodes import behaviour_policy, rollout
from clipft.collect.publish import push_dataset
from clipft.collect.samples import load_samples
from clipft.errors import ConfigError
from clipft.interrupt import StopRequest
from clipft.tasks import PAPER_TASKS

pytestmark = pytest.mark.metaworld

SMALL = {"image_size": 64, "episode_steps": 300}


def load(root, task):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(f"clipft/metaworld-{task}", root=root)


@pytest.fixture(scope="module")
def six_task_datasets(tmp_path_factory):
    output = tmp_path_factory.mktemp("six")
    cfg = CollectConfig(task="all", samples=150, output=str(output), **SMALL)
    results = collect(cfg, progress_factory=Progress())
    return cfg, results


def test_six_tasks_reload_with_plain_lerobot(six_task_datasets):
    cfg, results = six_task_datasets
    assert [result.task for result in results] == list(PAPER_TASKS)
    expected_keys = set(dataset_features(cfg.image_size)) | {
        "task",
        "timestamp",
        "frame_index",
        "episode_index",
        "index",
        "task_index",
    }
    for result in results:
        assert result.complete and result.samples == cfg.samples
        dataset = load(result.root, result.task)
        assert dataset.num_frames == cfg.samples
        assert dataset.meta.info.codebase_version == "v3.0"
        sample = dataset[len(dataset) // 2]
        assert set(sample) == expected_keys
        assert tuple(sample["observation.image"].shape) == (3, cfg.image_size, cfg.image_size)
        assert sample["task"] == PAPER_TASKS[result.task].t1
        for key in ("robot_position", "object_position", "target_position"):
            assert tuple(sample[key].shape) == (3,)
        meta = DatasetMeta.read(result.root)
        assert (meta.t1, meta.t2, meta.delta_y, meta.camera, meta.image_size) == (
            PAPER_TASKS[result.task].t1,
            PAPER_TASKS[result.task].t2,
            cfg.threshold,
            cfg.camera,
            cfg.image_size,
        )
        assert meta.config["samples"] == cfg.samples and meta.clipft_version
        assert (result.root / "README.md").is_file() and (result.root / "y_histogram.png").stat().st_size > 1000


def test_every_sample_obeys_the_threshold_and_both_directions_exist(six_task_datasets):
    cfg, results = six_task_datasets
    for result in results:
        columns = load_samples(
            result.root, ["y", "y_previous", "object_position", "target_position", "success", "success_distance"]
        )
        y = columns["y"].reshape(-1)
        change = y - columns["y_previous"].reshape(-1)
        assert np.all(np.abs(change) > cfg.threshold), result.task
        assert (change > 0).sum() > 10 and (change < 0).sum() > 10, result.task
        distance = np.linalg.norm(np.stack(columns["target_position"]) - np.stack(columns["object_position"]), axis=1)
        np.testing.assert_allclose(y, -distance, atol=1e-5)
        task = PAPER_TASKS[result.task]
        np.testing.assert_array_equal(
            columns["success"].reshape(-1), columns["success_distance"].reshape(-1) <= task.success_distance
        )


def test_coverage_counts_match_the_data_and_the_card(six_task_datasets):
    from clipft.collect.samples import coverage

    cfg, results = six_task_datasets
    for result in results:
        spread = coverage(result.root)
        columns = load_samples(result.root, ["y", "y_previous"])
        towards = int(((columns["y"] - columns["y_previous"]) > 0).sum())
        assert (spread.samples, spread.towards) == (cfg.samples, towards)
        assert sum(spread.towards_per_bin) == towards and sum(spread.away_per_bin) == cfg.samples - towards
        assert spread.bins_with_both_directions >= 1
        card = (result.root / "README.md").read_text()
        assert f"| {spread.bin_edges[0]:.3f} .. {spread.bin_edges[1]:.3f} | {spread.towards_per_bin[0]} |" in card


def test_stored_images_are_what_the_renderer_shows(six_task_datasets, tmp_path):
    """Replaying a rollout from its seed re-renders exactly the stored images (one render path)."""
    from clipft.sim.metaworld_scene import MetaWorldScene

    cfg, results = six_task_datasets
    result = results[1]
    dataset = load(result.root, result.task)
    first_episode = dataset.meta.episodes[0]
    stored = [
        dataset[index] for index in range(first_episode["dataset_from_index"], first_episode["dataset_from_index"] + 5)
    ]
    task = PAPER_TASKS[result.task]
    scene = MetaWorldScene(task, camera=cfg.camera, image_size=cfg.image_size, max_steps=cfg.episode_steps)
    episode = int(stored[0]["rollout_episode"])
    replay = rollout(scene, behaviour_policy(task, cfg, episode), task, cfg, episode, StopRequest())
    for sample, frame in zip(stored, replay, strict=False):  # replay yields the whole rollout
        image = (sample["observation.image"].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
        np.testing.assert_array_equal(image, frame["observation.image"])
        assert float(sample["y"]) == pytest.approx(float(frame["y"][0]))
    scene.close()


def test_a_view_dataset_stores_what_the_eval_fast_path_renders_and_trains_as_it_is(tmp_path):
    from types import SimpleNamespace

    import pyarrow.parquet as parquet

    from clipft.control.sim_world import fast_render_options
    from clipft.sim.scenes import make_scene
    from clipft.train.data import _decode, load_task_frames

    crop = [56, 28, 224, 196]
    cfg = CollectConfig(
        task="drawer-open", samples=20, output=str(tmp_path), view_size=32, view_crop=crop, episode_steps=300
    )
    result = collect(cfg, progress_factory=Progress())[0]
    dataset = load(result.root, "drawer-open")
    assert dataset.num_frames == 20 and tuple(dataset[0]["observation.image"].shape) == (3, 32, 32)
    meta = DatasetMeta.read(result.root)
    assert (meta.image_size, meta.view_size, meta.view_crop, meta.stored_size()) == (224, 32, crop, 32)
    assert "32x32, crop [56, 28, 224, 196] of the 224-px camera image" in (result.root / "README.md").read_text()

    # the images are those eval's fast path renders for a 32-px model with this crop
    scorer = SimpleNamespace(needs_images=True, image_size=32, crop=crop)
    task = PAPER_TASKS["drawer-open"]
    scene = make_scene(task, cfg.camera, 224, cfg.episode_steps, **fast_render_options(True, scorer, 224))
    episode = int(dataset[0]["rollout_episode"])
    replay = rollout(scene, behaviour_policy(task, cfg, episode), task, cfg, episode, StopRequest())
    for index, frame in zip(range(5), replay, strict=False):
        image = (dataset[index]["observation.image"].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
        np.testing.assert_array_equal(image, frame["observation.image"])
    scene.close()

    # training takes them as they are for a 32-px model with the view's crop (which its export then
    # records, for eval and scoring); other models, and one without the crop, are refused
    first = sorted((result.root / "data").glob("chunk-*/file-*.parquet"))[0]
    png = parquet.read_table(first, columns=["observation.image"]).column(0).to_pylist()[0]["bytes"]
    (frames,) = load_task_frames([str(result.root)], 32, crop=crop)
    assert tuple(frames.images.shape) == (20, 3, 32, 32)
    np.testing.assert_array_equal(frames.images[0].numpy(), _decode(png, 32))
    for size, model_crop in ((64, None), (32, [0, 0, 224, 224]), (32, None)):
        with pytest.raises(ConfigError, match="already a model's view"):
            load_task_frames([str(result.root)], size, crop=model_crop)
    with pytest.raises(ConfigError, match="--view-size"):
        collect(CollectConfig(**{**cfg.__dict__, "view_size": 64, "resume": True}), progress_factory=Progress())


@pytest.mark.parametrize("name", list(PAPER_TASKS))
def test_a_step_without_the_reward_reaches_the_same_state_and_success(name):
    """Collection steps with evaluate=False and asks for MetaWorld's info only on stored samples."""
    from clipft.sim.metaworld_scene import MetaWorldScene, Variation

    task = PAPER_TASKS[name]
    scenes = [MetaWorldScene(task, max_steps=200) for _ in range(2)]
    try:
        policy = behaviour_policy(task, CollectConfig(task=name), 0)
        observations = [scene.reset(Variation(0, 2)) for scene in scenes]
        policy.reset(observations[0])
        for _ in range(150):
            action = policy.act(observations[0])
            observations[0], info = scenes[0].step(action)
            observations[1], none = scenes[1].step(action, evaluate=False)
            assert none is None
            np.testing.assert_array_equal(observations[1].raw, observations[0].raw)
            assert scenes[1].evaluate(observations[1], action) == info
        assert scenes[1].env.curr_path_length == scenes[0].env.curr_path_length == 150
    finally:
        for scene in scenes:
            scene.close()


def test_interrupted_run_resumes_to_exactly_m_with_the_same_samples(tmp_path):
    samples = 260
    reference = collect(
        CollectConfig(task="drawer-close", samples=samples, output=str(tmp_path / "reference"), **SMALL),
        progress_factory=Progress(),
    )[0]

    output = tmp_path / "interrupted"
    cfg = CollectConfig(task="drawer-close", samples=samples, output=str(output), **SMALL)
    interrupt = Progress(on_update=lambda updates: updates == 1 and os.kill(os.getpid(), signal.SIGINT))
    first = collect(cfg, progress_factory=interrupt)[0]
    assert not first.complete and 0 < first.samples < samples
    assert load(first.root, "drawer-close").num_frames == first.samples  # finalized and valid after Ctrl-C

    with pytest.raises(ConfigError, match="--resume"):
        collect(cfg, progress_factory=Progress())
    assert load(first.root, "drawer-close").num_frames == first.samples  # untouched

    resumed = collect(
        CollectConfig(task="drawer-close", samples=samples, output=str(output), resume=True, **SMALL),
        progress_factory=Progress(),
    )[0]
    assert resumed.complete and resumed.samples == samples
    after, before = (
        load_samples(resumed.root, ["y", "rollout_episode", "rollout_step"]),
        load_samples(reference.root, ["y", "rollout_episode", "rollout_step"]),
    )
    for key in after:
        np.testing.assert_array_equal(after[key], before[key])

    again = collect(
        CollectConfig(task="drawer-close", samples=samples, output=str(output), resume=True, **SMALL),
        progress_factory=Progress(),
    )[0]
    assert again.samples == samples  # resuming a complete dataset adds nothing


def test_resume_with_other_settings_is_refused(tmp_path):
    collect(CollectConfig(task="window-open", samples=30, output=str(tmp_path), **SMALL), progress_factory=Progress())
    with pytest.raises(ConfigError, match="threshold"):
        collect(
            CollectConfig(task="window-open", samples=60, output=str(tmp_path), resume=True, threshold=0.002, **SMALL),
            progress_factory=Progress(),
        )


def test_two_workers_merge_into_one_dataset(tmp_path):
    cfg = CollectConfig(task="door-open", samples=200, output=str(tmp_path), workers=2, **SMALL)
    result = collect(cfg, progress_factory=Progress())[0]
    assert result.complete and result.samples == 200
    dataset = load(result.root, "door-open")
    assert dataset.num_frames == 200
    episodes = load_samples(result.root, ["rollout_episode"])["rollout_episode"].reshape(-1)
    assert len(np.unique(episodes)) == dataset.num_episodes  # each rollout once
    assert not (tmp_path / ".shards").exists()
    assert DatasetMeta.read(result.root).samples_target == 200


def test_whole_tasks_on_two_workers_are_the_one_worker_data_even_interrupted(tmp_path):
    columns = ["rollout_episode", "rollout_step", "y"]

    def config(output, workers, **options):
        return CollectConfig(
            task="drawer-close,window-close", samples=200, output=str(output), workers=workers, **SMALL, **options
        )

    one = [
        load_samples(result.root, columns)
        for result in collect(config(tmp_path / "one", 1), progress_factory=Progress())
    ]
    interrupt = Progress(on_update=lambda updates: updates == 1 and os.kill(os.getpid(), signal.SIGINT))
    first = collect(config(tmp_path / "two", 2), progress_factory=interrupt)
    assert not all(result.complete for result in first)
    results = collect(config(tmp_path / "two", 2, resume=True), progress_factory=Progress())
    assert [result.samples for result in results] == [200, 200]
    assert not (tmp_path / "two" / ".shards").exists()  # whole tasks: no shard was made
    for expected, result in zip(one, results, strict=True):
        stored = load_samples(result.root, columns)
        assert all(np.array_equal(expected[column], stored[column]) for column in columns)


def test_each_tasks_shards_merge_while_the_workers_collect_the_next(tmp_path):
    first = tmp_path / "drawer-close"
    seen = []  # at each progress update: is the first task's merged dataset there yet?
    # five tasks on two workers: the first is split and goes first, then each worker collects two
    # whole tasks (four times its shard), long enough for the merge to end before the workers do
    # (with one whole task each, an idle machine's workers could end first)
    tasks = "drawer-close,window-close,window-open,drawer-open,button-press"
    cfg = CollectConfig(task=tasks, samples=120, output=str(tmp_path), workers=2, **SMALL)
    results = collect(cfg, progress_factory=Progress(on_update=lambda _: seen.append(first.exists())))
    assert [result.samples for result in results] == [120] * 5
    assert results[0].root == first
    assert True in seen  # merged before the workers ended (the final merge runs after the last update)
    assert load(first, "drawer-close").num_frames == 120
    assert not (tmp_path / ".shards").exists()


def test_shards_over_machines_merge(tmp_path):
    from clipft.cli import main

    for index in range(2):
        cfg = CollectConfig(
            task="window-close", samples=81, output=str(tmp_path / f"part{index}"), shard=f"{index}/2", **SMALL
        )
        assert collect(cfg, progress_factory=Progress())[0].samples == (41 if index == 0 else 40)
    destination = tmp_path / "all" / "window-close"
    assert (
        main(
            [
                "merge",
                str(tmp_path / "part0" / "window-close"),
                str(tmp_path / "part1" / "window-close"),
                "--output",
                str(destination),
            ]
        )
        == 0
    )
    assert load(destination, "window-close").num_frames == 81
    episodes = load_samples(destination, ["rollout_episode"])["rollout_episode"].reshape(-1)
    assert set(np.unique(episodes) % 2) == {0, 1}
    assert (
        main(
            [
                "merge",
                str(tmp_path / "part0" / "window-close"),
                str(tmp_path / "part0" / "window-close"),
                "--output",
                str(tmp_path / "dup"),
            ]
        )
        == 2
    )
    assert not (tmp_path / "dup").exists()


def test_merging_the_same_shard_twice_is_refused(tmp_path):
    from clipft.collect.merge import MergeError, merge_datasets

    result = collect(
        CollectConfig(task="window-close", samples=20, output=str(tmp_path), **SMALL), progress_factory=Progress()
    )[0]
    with pytest.raises(MergeError, match="both hold rollout"):
        merge_datasets([result.root, result.root], tmp_path / "merged", "clipft/x", samples_target=40)
    assert not (tmp_path / "merged").exists()


def test_custom_task_with_its_own_texts(tmp_path):
    cfg = CollectConfig(
        task="button-press-v3",
        t1="press the button",
        t2="release the button",
        samples=20,
        output=str(tmp_path),
        **SMALL,
    )
    result = collect(cfg, progress_factory=Progress())[0]
    meta = DatasetMeta.read(result.root)
    assert (meta.env_id, meta.t1, meta.t2) == ("button-press-v3", "press the button", "release the button")
    assert load(result.root, "button-press").num_frames == 20


def test_unknown_metaworld_id_is_refused_before_writing(tmp_path):
    cfg = CollectConfig(task="levitate-v3", t1="up", t2="down", samples=5, output=str(tmp_path / "out"))
    with pytest.raises(ConfigError, match="not a MetaWorld v3 task"):
        collect(cfg, progress_factory=Progress())
    assert not (tmp_path / "out").exists()


def test_push_to_hub_goes_up_to_the_upload(tmp_path, monkeypatch):
    import lerobot.datasets.lerobot_dataset as lerobot_dataset

    calls = []

    class RecordingApi:
        def __getattr__(self, name):
            return lambda *args, **kwargs: calls.append((name, kwargs))

    monkeypatch.setattr(lerobot_dataset, "HfApi", RecordingApi)
    from huggingface_hub import DatasetCard

    monkeypatch.setattr(
        DatasetCard, "push_to_hub", lambda self, **kwargs: calls.append(("card", {"text": str(self), **kwargs}))
    )
    result = collect(
        CollectConfig(task="drawer-open", samples=20, output=str(tmp_path), **SMALL), progress_factory=Progress()
    )[0]
    push_dataset(result.root, "someone/clipft-drawer-open")
    names = [name for name, _ in calls]
    assert names[:2] == ["create_repo", "upload_folder"] and "card" in names
    upload = dict(calls)["upload_folder"]
    assert upload["repo_id"] == "someone/clipft-drawer-open" and str(upload["folder_path"]) == str(result.root)
    assert "open a drawer with a drawer handle" in dict(calls)["card"]["text"]


def test_a_resume_on_one_worker_merges_the_shards_a_killed_parallel_run_left(tmp_path):
    from clipft.collect.resume import check_resumable

    shard = collect(
        CollectConfig(task="drawer-open", samples=20, output=str(tmp_path / "shard"), **SMALL),
        progress_factory=Progress(),
    )[0]
    left = set(np.unique(load_samples(shard.root, ["rollout_episode"])["rollout_episode"]))
    output = tmp_path / "out"
    (output / ".shards" / "drawer-open").mkdir(parents=True)
    shard.root.rename(output / ".shards" / "drawer-open" / "worker-1")  # what a kill -9 of --workers 2 leaves
    cfg = CollectConfig(task="drawer-open", samples=40, output=str(output), resume=True, **SMALL)
    result = collect(cfg, progress_factory=Progress())[0]  # auto: 20 samples left, one rollout, one worker
    assert result.complete and load(result.root, "drawer-open").num_frames == 40
    assert not (output / ".shards").exists()
    episodes = load_samples(result.root, ["rollout_episode"])["rollout_episode"].reshape(-1)
    assert set(np.unique(episodes[:20])) == left and not set(np.unique(episodes[20:])) & left
    meta = DatasetMeta.read(result.root)
    assert meta.config["workers"] == 1  # the count that ran, not 0
    check_resumable(result.root, PAPER_TASKS["drawer-open"], CollectConfig(**{**cfg.__dict__, "workers": 4}))
    for changes, flag in (
        ({"episode_steps": 7}, "--episode-steps"),
        ({"behaviour": BehaviourConfig(start_away=0.5)}, "--behaviour.start-away"),
    ):
        with pytest.raises(ConfigError, match=f"collected with {flag}"):  # rollouts of another kind
            check_resumable(result.root, PAPER_TASKS["drawer-open"], CollectConfig(**{**cfg.__dict__, **changes}))


def test_interrupted_workers_keep_their_rollouts_and_resume(tmp_path):
    cfg = CollectConfig(task="drawer-open", samples=400, output=str(tmp_path), workers=2, **SMALL)
    interrupt = Progress(on_update=lambda updates: updates == 1 and os.kill(os.getpid(), signal.SIGINT))
    first = collect(cfg, progress_factory=interrupt)[0]
    assert 0 < first.samples < 400 and not first.complete
    assert load(first.root, "drawer-open").num_frames == first.samples
    assert not (tmp_path / ".shards").exists()  # shards were merged on the way out
    resumed = collect(CollectConfig(**{**cfg.__dict__, "resume": True}), progress_factory=Progress())[0]
    assert resumed.complete and load(resumed.root, "drawer-open").num_frames == 400
    episodes = load_samples(resumed.root, ["rollout_episode", "rollout_step"])
    pairs = set(
        zip(
            episodes["rollout_episode"].reshape(-1).tolist(), episodes["rollout_step"].reshape(-1).tolist(), strict=True
        )
    )
    assert len(pairs) == 400  # no sample stored twice
