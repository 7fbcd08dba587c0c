"""The run-folder rules shared by the trainer and the PPO baseline (clipft/train/run_folder.py)."""

from __future__ import annotations

import json
from dataclasses import dataclass

import pytest

from clipft.errors import ConfigError
from clipft.train.run_folder import (
    MetricsFile,
    check_run_folder,
    checkpoints,
    metrics_to_csv,
    save_config,
    write_checkpoint,
)


def test_a_checkpoint_killed_while_written_stays_invisible_and_is_cleaned_up(tmp_path):
    def files(folder):
        (folder / "model.zip").write_bytes(b"model")

    def killed(folder):
        (folder / "model.zip").write_bytes(b"half")
        raise KeyboardInterrupt("killed")  # stands in for a kill: the state file is never written

    write_checkpoint(tmp_path, "episode", 4, files, "state.json", '{"episodes": 4}\n', keep=2)
    with pytest.raises(KeyboardInterrupt):
        write_checkpoint(tmp_path, "episode", 8, killed, "state.json", '{"episodes": 8}\n', keep=2)
    assert [path.name for path in checkpoints(tmp_path, "episode", "state.json")] == ["episode-0000004"]
    assert (tmp_path / "checkpoints" / ".episode-0000008.partial").is_dir()
    for episodes in (8, 12):
        write_checkpoint(tmp_path, "episode", episodes, files, "state.json", f'{{"episodes": {episodes}}}\n', keep=2)
    assert sorted(path.name for path in (tmp_path / "checkpoints").iterdir()) == ["episode-0000008", "episode-0000012"]
    assert json.loads((tmp_path / "checkpoints" / "episode-0000012" / "state.json").read_text()) == {"episodes": 12}


@dataclass
class Settings:
    output: str
    seed: int = 0
    episodes: int = 10
    resume: bool = False


def test_a_folder_with_a_run_needs_resume_and_its_settings(tmp_path):
    run = tmp_path / "run"
    save_config(Settings(str(run)), run / "config.yaml", "clipft baseline ppo")
    assert (run / "config.yaml").read_text().startswith("# Repeat: clipft baseline ppo")
    with pytest.raises(ConfigError, match="already holds a run"):
        check_run_folder(Settings(str(run)), Settings, "clipft baseline ppo")
    with pytest.raises(ConfigError, match=r"other settings \(seed\).*clipft baseline ppo"):
        check_run_folder(Settings(str(run), seed=1, resume=True), Settings, "clipft baseline ppo")
    with pytest.raises(ConfigError, match=r"other settings \(episodes\)"):
        check_run_folder(Settings(str(run), episodes=20, resume=True), Settings, "clipft train")
    check_run_folder(Settings(str(run), episodes=20, resume=True), Settings, "x", resumable=("resume", "episodes"))
    check_run_folder(Settings(str(tmp_path / "new")), Settings, "x")  # a new folder


def test_the_metrics_tracker_writes_one_row_per_log(tmp_path):
    tracker = MetricsFile(tmp_path)
    tracker.log({"loss": 0.5, "lr": 1e-3}, step=1)
    tracker.log({"accuracy/drawer-open": 0.75}, step=2)
    rows = [json.loads(line) for line in (tmp_path / "metrics.jsonl").read_text().splitlines()]
    assert rows == [{"step": 1, "loss": 0.5, "lr": 1e-3}, {"step": 2, "accuracy/drawer-open": 0.75}]
    assert metrics_to_csv(tmp_path).read_text().splitlines()[0] == "step,accuracy/drawer-open,loss,lr"
