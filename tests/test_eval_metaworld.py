"""clipft eval smoke runs: every output file, resume after an interrupt, and bad suites."""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pytest
from conftest import Progress

from clipft.errors import ConfigError, ModelError, TaskError
from clipft.eval.config import EvalConfig, ScorerConfig
from clipft.eval.evaluate import evaluate
from clipft.models import ModelConfig

pytestmark = pytest.mark.metaworld


@pytest.fixture(scope="module")
def heldout(tmp_path_factory):
    from clipft.collect.collector import collect
    from clipft.collect.config import CollectConfig

    output = tmp_path_factory.mktemp("heldout")
    collect(
        CollectConfig(task="window-close", samples=40, output=str(output), image_size=64, episode_steps=150, seed=2000),
        progress_factory=Progress(),
    )
    return str(output / "window-close")


def suite(output, **changes) -> EvalConfig:
    config = EvalConfig(
        tasks="window-close",
        trials=3,
        steps=30,
        lockstep=2,
        image_size=64,
        output=str(output),
        scorers=[
            ScorerConfig(name="Goal", kind="goal"),
            ScorerConfig(name="tiny", kind="clip", model=ModelConfig(architecture="clipft-tiny-p16-112")),
        ],
    )
    for key, value in changes.items():
        setattr(config, key, value)
    return config


def test_eval_writes_every_output(tmp_path, heldout):
    results = evaluate(
        suite(tmp_path / "run", text_accuracy_datasets=[heldout], text_accuracy_pairs=100), progress_factory=Progress()
    )
    assert results["complete"]
    for name in (
        "table.md",
        "results.json",
        "results.csv",
        "episodes.jsonl",
        "config.yaml",
        "distance_window-close.png",
        "success.png",
    ):
        assert (tmp_path / "run" / name).is_file(), name
    records = [json.loads(line) for line in (tmp_path / "run" / "episodes.jsonl").read_text().splitlines()]
    assert sorted((row["scorer"], row["trial"]) for row in records) == [
        ("Goal", 0),
        ("Goal", 1),
        ("Goal", 2),
        ("tiny", 0),
        ("tiny", 1),
        ("tiny", 2),
    ]
    assert all(
        {"variation_seed", "variation_index", "success_any", "success_final", "final_distance", "metaworld_success_any"}
        <= set(row)
        for row in records
    )
    for scorer in ("Goal", "tiny"):  # the closed-loop signal agreement pools the trials' random moves
        by_bin = np.sum([row["probe_signal"] for row in records if row["scorer"] == scorer], axis=0)  # (bins, 2)
        agree, counted = by_bin.sum(axis=0)
        assert by_bin.shape == (5, 2) and np.all(by_bin[:, 0] <= by_bin[:, 1])
        entry = results["success"]["window-close"][scorer]
        if counted:
            assert entry["probe_signal_agreement"] == pytest.approx(agree / counted)
            assert entry["probe_moves"] == counted
            assert [count for _, count in entry["probe_signal_by_distance"].values()] == by_bin[:, 1].tolist()
        else:
            assert "probe_signal_agreement" not in entry
    assert 0.0 <= results["text_accuracy"]["window-close"]["tiny"] <= 1.0
    bins = results["text_accuracy_by_gap"]["window-close"]["tiny"]
    assert sum(count for _, count in bins.values()) == 100, "every pair falls in one |y2 - y1| bin"
    weighted = sum(value * count for value, count in bins.values() if count)
    assert weighted / 100 == pytest.approx(results["text_accuracy"]["window-close"]["tiny"])
    table = (tmp_path / "run" / "table.md").read_text()
    assert "| window-close |" in table and "Text accuracy" in table and "by |y2 - y1|" in table


def test_same_suite_and_seed_give_the_same_records(tmp_path):
    first = evaluate(suite(tmp_path / "a", scorers=[ScorerConfig()]), progress_factory=Progress())
    second = evaluate(suite(tmp_path / "b", scorers=[ScorerConfig()]), progress_factory=Progress())
    assert first["success"] == second["success"]
    assert (tmp_path / "a" / "episodes.jsonl").read_text() == (tmp_path / "b" / "episodes.jsonl").read_text()


def test_interrupted_eval_keeps_finished_trials_and_resumes(tmp_path):
    config = suite(tmp_path / "run", scorers=[ScorerConfig()], trials=4)
    interrupt = Progress(on_update=lambda updates: updates == 1 and os.kill(os.getpid(), signal.SIGINT))
    first = evaluate(config, progress_factory=interrupt)
    assert not first["complete"]
    kept = (tmp_path / "run" / "episodes.jsonl").read_text().splitlines()
    assert len(kept) == 2  # the first lockstep chunk finished before the stop
    with pytest.raises(ConfigError, match="--resume"):
        evaluate(config, progress_factory=Progress())
    config.resume = True
    resumed = evaluate(config, progress_factory=Progress())
    lines = (tmp_path / "run" / "episodes.jsonl").read_text().splitlines()
    assert resumed["complete"] and len(lines) == 4 and lines[:2] == kept


def test_a_resume_with_another_worker_count_is_not_refused(tmp_path):
    config = suite(tmp_path / "run", scorers=[ScorerConfig()], trials=2)  # one lockstep batch
    evaluate(config, progress_factory=Progress())
    assert "workers: 0" in (tmp_path / "run" / "config.yaml").read_text()  # auto, not this machine's count
    kept = (tmp_path / "run" / "episodes.jsonl").read_text().splitlines()
    config.trials, config.workers, config.resume = 4, 3, True
    resumed = evaluate(config, progress_factory=Progress())
    lines = (tmp_path / "run" / "episodes.jsonl").read_text().splitlines()
    assert resumed["complete"] and len(lines) == 4 and lines[:2] == kept


def test_bad_suites_fail_before_any_trial(tmp_path, heldout):
    import shutil

    with pytest.raises(TaskError):
        evaluate(suite(tmp_path / "a", tasks="drawer-opne"), progress_factory=Progress())
    with pytest.raises(ModelError):
        evaluate(
            suite(
                tmp_path / "b",
                scorers=[
                    ScorerConfig(name="x", kind="clip", model=ModelConfig(pretrained=str(tmp_path / "missing.pt")))
                ],
            ),
            progress_factory=Progress(),
        )
    stripped = tmp_path / "no-texts"
    shutil.copytree(heldout, stripped)
    (stripped / "meta" / "clipft.json").unlink()
    with pytest.raises(ConfigError, match="no task texts"):
        evaluate(suite(tmp_path / "c", text_accuracy_datasets=[str(stripped)]), progress_factory=Progress())
    for name in ("a", "b", "c"):
        assert not (tmp_path / name / "episodes.jsonl").exists()


def _records(folder):
    lines = (folder / "episodes.jsonl").read_text().splitlines()
    return sorted((json.loads(line) for line in lines), key=lambda row: (row["task"], row["scorer"], row["trial"]))


def test_shards_and_workers_give_the_records_of_one_run(tmp_path):
    from clipft.eval.evaluate import merge_evaluations

    scorers = [ScorerConfig(), ScorerConfig(name="No signal", kind="none")]
    whole = evaluate(suite(tmp_path / "whole", scorers=scorers, trials=4), progress_factory=Progress())
    for index in range(2):
        evaluate(
            suite(tmp_path / f"s{index}", scorers=scorers, trials=4, shard=f"{index}/2"), progress_factory=Progress()
        )
    assert [row["trial"] for row in _records(tmp_path / "s1")] == [1, 3, 1, 3]
    merged = merge_evaluations([tmp_path / "s0", tmp_path / "s1"], tmp_path / "merged")
    assert merged["complete"] and merged["success"] == whole["success"]
    assert _records(tmp_path / "merged") == _records(tmp_path / "whole")
    parallel = evaluate(suite(tmp_path / "parallel", scorers=scorers, trials=4, workers=2), progress_factory=Progress())
    assert parallel["success"] == whole["success"]
    assert _records(tmp_path / "parallel") == _records(tmp_path / "whole")
    assert not (tmp_path / "parallel" / ".workers").exists()
    assert "No signal" in (tmp_path / "whole" / "table.md").read_text()
    with pytest.raises(ConfigError, match="another suite"):
        evaluate(suite(tmp_path / "other", scorers=scorers, trials=4, seed=5, shard="1/2"), progress_factory=Progress())
        merge_evaluations([tmp_path / "s0", tmp_path / "other"], tmp_path / "bad")


def test_gif_of_trial_zero_and_a_killed_workers_records_are_kept(tmp_path):
    from PIL import Image

    config = suite(tmp_path / "run", scorers=[ScorerConfig()], trials=2, gif=True, gif_every=10)
    evaluate(config, progress_factory=Progress())
    gif = Image.open(tmp_path / "run" / "gif_window-close_Goal.gif")
    assert gif.n_frames == 4  # reset, steps 10, 20, 30
    # records of a killed parallel run (one cut mid-line) are folded in on --resume
    records = (tmp_path / "run" / "episodes.jsonl").read_text().splitlines()
    (tmp_path / "run" / "episodes.jsonl").write_text(records[0] + "\n")
    workers = tmp_path / "run" / ".workers"
    workers.mkdir()
    (workers / "worker-1.jsonl").write_text(records[1] + "\n" + records[1][:20])
    config.resume, config.gif = True, False
    resumed = evaluate(config, progress_factory=Progress())
    assert resumed["complete"] and (tmp_path / "run" / "episodes.jsonl").read_text().splitlines() == records


def test_a_perturbed_column_has_no_text_accuracy(tmp_path, heldout):
    """The held-out sets are clean renders, so a perturbed column's A would be its clean A under its name."""
    from clipft.eval.report import text_accuracy_sections
    from clipft.eval.text_accuracy import text_accuracy_table
    from clipft.scorers import load_scorer_models
    from clipft.sim.perturb import PerturbationConfig
    from clipft.tasks import resolve_tasks

    config = suite(tmp_path, text_accuracy_datasets=[heldout], text_accuracy_pairs=50)
    clean = config.scorers[1]
    config.scorers.append(
        ScorerConfig(name="tiny jpeg", kind="clip", model=clean.model, perturbation=PerturbationConfig(jpeg="middle"))
    )
    table, by_gap = text_accuracy_table(config, resolve_tasks(config.tasks), load_scorer_models(config.scorers))
    assert set(table["window-close"]) == set(by_gap["window-close"]) == {"tiny"}
    results = {"tasks": ["window-close"], "text_accuracy": table, "text_accuracy_by_gap": by_gap}
    (title, *_), *_ = [part.splitlines() for part in text_accuracy_sections(config, results)]
    assert "perturbed columns: -, the held-out images are clean" in title
