"""Durable datasets: every saved episode is complete on disk; damage is found, named and repaired.

The datasets here are built with LeRobot from synthetic frames (no simulator); the kill -9 runs
of collect, train and eval are ``make faults`` (scripts/fault_injection.py).
"""

from __future__ import annotations

import json
import os
import shutil

import numpy as np
import pyarrow.parquet as parquet
import pytest

from clipft.cli import main
from clipft.collect.config import CollectConfig
from clipft.collect.dataset import DatasetMeta, create_dataset, sample_frame
from clipft.collect.integrity import DatasetDamaged, check_dataset, inspect_dataset, repair_dataset, seal_episode
from clipft.tasks import resolve_tasks

TASK = resolve_tasks("drawer-open")[0]
EPISODE_LENGTHS = [5, 7, 4, 6]


def frame(episode: int, step: int) -> dict:
    image = np.full((32, 32, 3), (episode * 40 + step) % 256, dtype=np.uint8)
    position = np.array([0.01 * step, 0.0, 0.0])
    return sample_frame(
        image=image,
        state=np.append(position, 1.0),
        action=np.zeros(4),
        robot=position,
        obj=position,
        target=np.zeros(3),
        y=-0.01 * step,
        y_previous=-0.01 * (step - 1),
        distance=0.01 * step,
        success=False,
        metaworld_success=False,
        step=step,
        episode=episode,
        task=TASK.t1,
    )


def build(root, episodes=EPISODE_LENGTHS, finalize=True, first_rollout=0):
    """A clipft dataset of synthetic episodes, saved as ``collect`` saves them (sealed after each)."""
    dataset = create_dataset(root, TASK, 32)
    DatasetMeta.for_task(TASK, CollectConfig(image_size=32, samples=sum(episodes))).write(root)
    for episode, length in enumerate(episodes):
        for step in range(1, length + 1):
            dataset.add_frame(frame(first_rollout + episode, step))
        dataset.save_episode()
        seal_episode(dataset)
    dataset.writer.stop_image_writer()
    if finalize:
        dataset.finalize()
    return root


def load(root):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("clipft/metaworld-drawer-open", root=root)


def files(root, pattern="data/chunk-*/file-*.parquet"):
    return sorted(root.glob(pattern))


def truncate(path):
    os.truncate(path, path.stat().st_size // 2)


def test_every_saved_episode_is_complete_on_disk_without_finalize(tmp_path):
    root = build(tmp_path / "ds", finalize=False)  # as a kill -9 after the last save leaves it
    assert len(files(root)) == len(EPISODE_LENGTHS)
    assert len(files(root, "meta/episodes/chunk-*/file-*.parquet")) == len(EPISODE_LENGTHS)
    for path in files(root):
        parquet.read_table(path)  # every footer written
    assert inspect_dataset(root).ok
    assert load(root).num_frames == sum(EPISODE_LENGTHS)


def test_a_kill_while_saving_the_last_episode_is_repaired_to_the_intact_prefix(tmp_path):
    root = build(tmp_path / "ds")
    truncate(files(root)[-1])  # the data file of the episode being written
    files(root, "meta/episodes/chunk-*/file-*.parquet")[-1].unlink()  # its metadata never flushed
    orphan = root / "images" / "observation.image" / "episode-000004" / "frame-000000.png"
    orphan.parent.mkdir(parents=True)
    orphan.write_bytes(b"png")
    inspection = inspect_dataset(root)
    assert not inspection.ok and inspection.tail_only
    assert (inspection.kept_episodes, inspection.kept_frames) == (3, sum(EPISODE_LENGTHS[:3]))
    repair = repair_dataset(root)
    assert (repair.kept_episodes, repair.kept_frames, repair.dropped_episodes) == (3, 16, 0)
    assert not (root / "images").exists()
    assert inspect_dataset(root).ok
    info = json.loads((root / "meta" / "info.json").read_text())
    assert (info["total_episodes"], info["total_frames"]) == (3, 16)
    dataset = load(root)
    assert dataset.num_frames == 16 and dataset.num_episodes == 3
    assert int(dataset[15]["rollout_step"]) == EPISODE_LENGTHS[2]


def test_a_saved_data_file_without_its_metadata_row_is_dropped(tmp_path):
    root = build(tmp_path / "ds")
    files(root, "meta/episodes/chunk-*/file-*.parquet")[-1].unlink()  # killed between the two closes
    inspection = inspect_dataset(root)
    assert inspection.tail_only and inspection.kept_episodes == 3
    assert any("does not list" in problem for problem in inspection.problems)
    repair_dataset(root)
    assert len(files(root)) == 3 and load(root).num_episodes == 3


def test_metadata_that_disagrees_with_the_data_is_rebuilt(tmp_path):
    root = build(tmp_path / "ds")
    info_path = root / "meta" / "info.json"
    info = json.loads(info_path.read_text())
    info["total_frames"] += 5
    info_path.write_text(json.dumps(info))
    (root / "meta" / "stats.json").write_text('{"observation.state": ')  # cut mid-write
    inspection = inspect_dataset(root)
    assert any("meta/info.json says 4 episodes and 27 samples" in problem for problem in inspection.problems)
    assert any("meta/stats.json" in problem for problem in inspection.problems)
    repair = repair_dataset(root)
    assert repair.kept_episodes == 4 and inspect_dataset(root).ok
    assert load(root).meta.stats["observation.state"]["max"][0] == pytest.approx(0.01 * max(EPISODE_LENGTHS))


def assert_sorted_keys(node, where="stats.json"):
    if isinstance(node, dict):
        assert list(node) == sorted(node), f"{where}: keys {list(node)}"
        for key, value in node.items():
            assert_sorted_keys(value, f"{where}/{key}")


def test_stats_json_has_sorted_keys_after_saving_merging_and_repairing(tmp_path):
    """LeRobot writes meta/stats.json in set order (it changes with Python's string hashing), so
    clipft rewrites it sorted wherever a dataset is finished; plain LeRobot still loads it."""
    from clipft.collect.merge import merge_datasets

    first = build(tmp_path / "first")
    second = build(tmp_path / "second", episodes=[3, 2], first_rollout=len(EPISODE_LENGTHS))
    merged = tmp_path / "merged"
    merge_datasets([first, second], merged, "clipft/metaworld-drawer-open", samples_target=27)
    for root, frames, longest in ((first, 22, 7), (second, 5, 3), (merged, 27, 7)):
        text = (root / "meta" / "stats.json").read_text()
        stats = json.loads(text)
        assert len(stats) > 5 and "observation.state" in stats
        assert_sorted_keys(stats)
        assert text == json.dumps(stats, indent=4, ensure_ascii=False, sort_keys=True)  # LeRobot's layout
        assert not list((root / "meta").glob("*.tmp"))
        dataset = load(root)
        assert dataset.num_frames == frames
        assert dataset.meta.stats["observation.state"]["max"][0] == pytest.approx(0.01 * longest)

    stats_path = first / "meta" / "stats.json"
    unsorted = dict(reversed(json.loads(stats_path.read_text()).items()))
    stats_path.write_text(json.dumps(unsorted, indent=4))
    info_path = first / "meta" / "info.json"
    info_path.write_text(json.dumps({**json.loads(info_path.read_text()), "total_frames": 1}))  # so repair runs
    assert repair_dataset(first).kept_episodes == len(EPISODE_LENGTHS)
    assert_sorted_keys(json.loads(stats_path.read_text()))
    assert load(first).num_frames == sum(EPISODE_LENGTHS)


def test_damage_before_the_last_episode_is_named_and_not_taken_for_a_kill(tmp_path):
    root = build(tmp_path / "ds")
    damaged = files(root)[1]
    truncate(damaged)
    inspection = inspect_dataset(root)
    assert not inspection.tail_only and inspection.kept_episodes == 1
    with pytest.raises(DatasetDamaged) as error:
        check_dataset(root)
    message = str(error.value)
    assert "data/chunk-000/file-001.parquet is truncated or unreadable (no parquet footer" in message
    assert f"clipft repair {root}" in message and "keeps its first 1 episodes, 5 samples" in message


def test_a_row_without_its_image_is_found(tmp_path):
    root = build(tmp_path / "ds")
    path = files(root)[2]
    table = parquet.read_table(path)
    images = table.column("observation.image").to_pylist()
    images[1] = {"bytes": None, "path": None}
    import pyarrow as pa

    column = pa.array(images, type=table.schema.field("observation.image").type)
    parquet.write_table(
        table.set_column(table.schema.get_field_index("observation.image"), "observation.image", column), path
    )
    inspection = inspect_dataset(root)
    assert any("file-002.parquet: episode 2 has 1 rows without an image" in p for p in inspection.problems)
    assert inspection.kept_episodes == 2


def error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert not any("Traceback" in line for line in err), err
    lines = [line for line in err if line.startswith("error:")]
    assert len(lines) == 1, err
    return lines[0]


def snapshot(root) -> dict:
    return {str(path): path.read_bytes() for path in sorted(root.rglob("*")) if path.is_file()}


def test_info_train_and_resume_on_a_damaged_dataset_name_the_file_and_write_nothing(tmp_path, capsys):
    output = tmp_path / "datasets"
    root = build(output / TASK.name)
    truncate(files(root)[0])
    before = snapshot(root)
    assert main(["info", str(root)]) == 2
    assert "file-000.parquet is truncated" in error_line(capsys)
    run = tmp_path / "run"
    assert main(["train", "--data.datasets", f"[{root}]", "--output", str(run), "--steps", "1"]) == 2
    line = error_line(capsys)
    assert "file-000.parquet is truncated" in line and f"clipft repair {root}" in line
    resume = ["collect", "--task", TASK.name, "--image-size", "32", "--output", str(output), "--resume"]
    assert main(resume) == 2
    assert "file-000.parquet is truncated" in error_line(capsys)
    assert snapshot(root) == before  # nothing written or repaired behind the user's back
    assert not run.exists() or not any(run.iterdir())


def test_clipft_repair_checks_then_repairs(tmp_path, capsys):
    root = build(tmp_path / "ds")
    truncate(files(root)[-1])
    assert main(["repair", str(root), "--check"]) == 1
    assert "file-003.parquet is truncated" in capsys.readouterr().out
    assert main(["repair", str(root)]) == 0
    assert "kept 3 episodes, 16 samples" in capsys.readouterr().out
    assert main(["repair", str(root)]) == 0
    assert "intact, 3 episodes" in capsys.readouterr().out
    shutil.rmtree(root / "meta")
    assert main(["repair", str(root)]) == 2


class FakeAccelerator:
    """accelerate's checkpoint calls, single process; ``fail_after`` files simulates a kill mid-save."""

    is_main_process = True

    def __init__(self, fail_after: int | None = None):
        self.fail_after = fail_after

    def wait_for_everyone(self) -> None:
        pass

    def save_state(self, folder: str) -> None:
        from pathlib import Path

        Path(folder).mkdir(parents=True, exist_ok=True)
        for number in range(3):
            if self.fail_after is not None and number >= self.fail_after:
                raise KeyboardInterrupt("killed")  # stands in for a kill: nothing after this runs
            (Path(folder) / f"part-{number}.bin").write_bytes(b"x" * 10)


def test_a_dataset_lerobot_044_wrote_is_named_in_one_line_and_converted_by_repair(tmp_path, capsys):
    """clipft with lerobot 0.4.4 left data_files_size_in_mb 0 in meta/info.json (its per-episode sealing);
    lerobot 0.6 refuses to load that. clipft says so in one line, and ``clipft repair`` converts it in place."""
    root = build(tmp_path / "ds")
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["data_files_size_in_mb"] == 100  # what clipft writes now (LeRobot's default)
    info["data_files_size_in_mb"] = 0
    (root / "meta" / "info.json").write_text(json.dumps(info, indent=4))
    capsys.readouterr()
    with pytest.raises(ValueError, match="must be positive"):
        load(root)
    assert main(["info", str(root)]) == 2  # the CLI's exit status for bad input
    message = capsys.readouterr().err.strip()
    assert "\n" not in message and "lerobot 0.4.4" in message and f"clipft repair {root}" in message
    assert main(["repair", str(root)]) == 0
    assert json.loads((root / "meta" / "info.json").read_text())["data_files_size_in_mb"] == 100
    assert inspect_dataset(root).ok and load(root).num_frames == sum(EPISODE_LENGTHS)


def test_a_checkpoint_killed_mid_save_is_never_taken_and_the_last_complete_one_survives(tmp_path):
    from clipft.train.run_folder import latest_checkpoint, save_checkpoint

    run = tmp_path / "run"
    save_checkpoint(FakeAccelerator(), run, 5, keep=1)
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(FakeAccelerator(fail_after=1), run, 10, keep=1)
    assert latest_checkpoint(run).name == "step-0000005"  # the partial step 10 is invisible
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(FakeAccelerator(fail_after=2), run, 5, keep=1)  # the same step saved again, killed
    assert latest_checkpoint(run).name == "step-0000005" and len(list(latest_checkpoint(run).iterdir())) == 4
    save_checkpoint(FakeAccelerator(), run, 10, keep=1)
    assert [path.name for path in (run / "checkpoints").iterdir()] == ["step-0000010"]  # rotated, partials gone


def test_resume_drops_the_metrics_logged_after_the_checkpoint(tmp_path):
    from clipft.train.run_folder import trim_metrics

    path = tmp_path / "metrics.jsonl"
    path.write_text("".join(json.dumps({"step": step, "loss": 1.0}) + "\n" for step in range(1, 9)) + '{"step": 9, "lo')
    trim_metrics(tmp_path, 5)
    assert [json.loads(line)["step"] for line in path.read_text().splitlines()] == [1, 2, 3, 4, 5]
    path.write_text("".join(json.dumps({"update": update, "episodes": 4 * update}) + "\n" for update in range(1, 5)))
    trim_metrics(tmp_path, 2, key="update")  # PPO's rows count updates
    assert [json.loads(line)["update"] for line in path.read_text().splitlines()] == [1, 2]


@pytest.mark.faults
@pytest.mark.metaworld
def test_collect_killed_with_sigkill_resumes_to_the_uninterrupted_samples(tmp_path, capsys):
    """The quick version of ``make faults``: one kill -9 of a real collection (~1-2 min)."""
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "scripts" / "fault_injection.py"
    spec = importlib.util.spec_from_file_location("fault_injection", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--only", "collect", "--kills", "1", "--keep", str(tmp_path)]) == 0
    result = json.loads((tmp_path / "faults.json").read_text())["collect"]
    assert result["kills"] == result["resumes_completed"] == 1 and result["saved_samples_lost"] == 0
    assert result["equal"] and result["plain_lerobot_frames"] == result["reference_samples"] == 300


def test_a_dataset_killed_before_its_first_episode_is_collected_from_the_start(tmp_path):
    from clipft.collect.resume import repair_for_resume

    root = build(tmp_path / "ds", episodes=[])  # created, clipft.json written, no episode saved
    inspection = inspect_dataset(root)
    assert not inspection.ok and inspection.tail_only and inspection.kept_episodes == 0
    assert "no saved episode" in inspection.message()
    repair_for_resume(root)
    assert not root.exists()


def test_the_fault_injection_windows_open_only_while_a_kill_can_do_damage(tmp_path):
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "scripts" / "fault_injection.py"
    spec = importlib.util.spec_from_file_location("fault_injection", script)
    faults = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(faults)

    root = build(tmp_path / "ds")
    (saving, is_saving), (unsealed, is_unsealed) = faults.collect_windows(root, 2)
    assert (saving, unsealed) == ("episode saved", "data file unsealed")
    assert is_saving() is None and is_unsealed() is None  # every episode sealed
    opened = root / "data" / "chunk-000" / "file-004.parquet"
    opened.write_bytes(b"PAR1")  # what ParquetWriter leaves before the footer: the header alone
    assert is_unsealed() == "data/chunk-000/file-004.parquet without footer, metadata missing"
    opened.unlink()
    (root / "meta" / "episodes" / "chunk-000" / "file-003.parquet").unlink()
    assert is_unsealed() == "data/chunk-000/file-003.parquet sealed, metadata missing"
    (root / "images" / "observation.image" / "episode-000004").mkdir(parents=True)
    assert is_saving() is None
    (root / "images" / "observation.image" / "episode-000004" / "frame-000000.png").write_bytes(b"x")
    assert is_saving() == "PNGs under images/"

    run = tmp_path / "run"
    _, is_writing = faults.checkpoint_window(run)
    assert is_writing() is None
    (run / "checkpoints" / "step-5").mkdir(parents=True)
    assert is_writing() is None
    (run / "checkpoints" / ".step-10.partial").mkdir()
    assert is_writing() == ".step-10.partial" and faults.partials(run) == [".step-10.partial"]
