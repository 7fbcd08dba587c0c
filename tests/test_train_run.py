"""In-process training runs on small collected datasets: smoke, exact resume, export, bad input."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
from pathlib import Path

import pytest
import torch
from conftest import Progress

from clipft.collect.collector import collect
from clipft.collect.config import CollectConfig
from clipft.errors import ConfigError
from clipft.models import ModelConfig, ModelError
from clipft.train.config import DataConfig, TrainConfig
from clipft.train.trainer import train

pytestmark = pytest.mark.metaworld
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def datasets(tmp_path_factory) -> list[str]:
    output = tmp_path_factory.mktemp("data")
    collect(
        CollectConfig(task="drawer-open,window-open", samples=80, output=str(output), image_size=64, episode_steps=150),
        progress_factory=Progress(),
    )
    return [str(output / "drawer-open"), str(output / "window-open")]


def smoke_config(datasets, output, **changes) -> TrainConfig:
    config = TrainConfig(
        output=str(output),
        model=ModelConfig(architecture="clipft-tiny-p16-112"),
        data=DataConfig(datasets=list(datasets), validation_fraction=0.34, validation_pairs=50),
        steps=6,
        pairs_per_step=8,
        warmup_steps=2,
        eval_every=3,
        checkpoint_every=3,
        log_every=1,
        cpu=True,
    )
    for key, value in changes.items():
        setattr(config, key, value)
    return config


def smoke_suite(output, scorers, **changes):
    """A two-trial drawer-open evaluation of ``scorers`` at 64 px, written to ``output``."""
    import dataclasses

    from clipft.eval.config import EvalConfig

    config = EvalConfig(
        tasks="drawer-open",
        trials=2,
        steps=6,
        lockstep=2,
        image_size=64,
        substeps=2,
        output=str(output),
        scorers=scorers,
    )
    return dataclasses.replace(config, **changes)


def test_smoke_train_writes_metrics_checkpoints_and_export(datasets, tmp_path):
    result = train(smoke_config(datasets, tmp_path / "run"), progress_factory=Progress())
    assert result.complete and result.step == 6
    assert set(result.accuracy) == {"drawer-open", "window-open"}
    assert all(0.0 <= value <= 1.0 for value in result.accuracy.values())
    lines = (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()
    assert (
        len([line for line in lines if '"loss"' in line]) == 6
        and len([line for line in lines if "accuracy/" in line]) == 2
    )
    assert (tmp_path / "run" / "config.yaml").read_text().startswith("# Repeat: clipft train")
    assert '"image_crop": []' in (result.export / "clipft.json").read_text()  # the whole image
    for name in (
        "open_clip_config.json",
        "open_clip_model.safetensors",
        "README.md",
        "clipft.json",
        "config.yaml",
        "metrics.csv",
    ):
        assert (result.export / name).is_file(), name
    card = (result.export / "README.md").read_text()
    assert (
        "open a drawer with a drawer handle" in card and "drawer-open" in card and "$" not in card.split("```yaml")[0]
    )


def test_exported_folder_loads_in_plain_open_clip_with_the_same_features(datasets, tmp_path):
    import open_clip

    result = train(smoke_config(datasets, tmp_path / "run"), progress_factory=Progress())
    model, _, preprocess = open_clip.create_model_and_transforms(f"local-dir:{result.export}")
    model.eval()
    trained = result.model.eval()
    images = torch.rand(3, 3, 112, 112)
    tokens = open_clip.get_tokenizer(f"local-dir:{result.export}")(["open a drawer with a drawer handle"])
    with torch.no_grad():
        torch.testing.assert_close(model.encode_image(images), trained.encode_image(images))
        torch.testing.assert_close(model.encode_text(tokens), trained.encode_text(tokens))


def test_stopped_and_resumed_run_ends_with_the_same_weights(datasets, tmp_path):
    from safetensors.torch import load_file

    reference = train(smoke_config(datasets, tmp_path / "reference"), progress_factory=Progress())
    interrupt = Progress(on_update=lambda updates: updates == 4 and os.kill(os.getpid(), signal.SIGINT))
    stopped = train(smoke_config(datasets, tmp_path / "resumed"), progress_factory=interrupt)
    assert not stopped.complete and stopped.step == 4 and stopped.export is None
    with pytest.raises(ConfigError, match="--resume"):
        train(smoke_config(datasets, tmp_path / "resumed"), progress_factory=Progress())
    resumed = train(smoke_config(datasets, tmp_path / "resumed", resume=True), progress_factory=Progress())
    assert resumed.complete and resumed.step == 6
    expected = load_file(reference.export / "open_clip_model.safetensors")
    actual = load_file(resumed.export / "open_clip_model.safetensors")
    assert expected.keys() == actual.keys()
    for name in expected:
        torch.testing.assert_close(actual[name], expected[name], rtol=0, atol=0, msg=name)


def test_in_batch_negatives_option_trains(datasets, tmp_path):
    config = smoke_config(datasets, tmp_path / "run")
    config.data.in_batch_negatives = True
    result = train(config, progress_factory=Progress())
    assert result.complete and "in-batch negatives" in (result.export / "README.md").read_text()


def test_frame_groups_option_trains_on_their_pairs(datasets, tmp_path):
    config = smoke_config(datasets, tmp_path / "run")
    config.data.group_size = 4  # 16 frames a step in 4 groups: 24 pairs instead of 8
    result = train(config, progress_factory=Progress())
    assert result.complete and set(result.accuracy) == {"drawer-open", "window-open"}
    rows = [json.loads(line) for line in (result.run / "metrics.jsonl").read_text().splitlines()]
    losses = [row["loss"] for row in rows if "loss" in row]
    assert len(losses) == 6 and all(math.isfinite(loss) for loss in losses)
    assert "group_size: 4" in (result.run / "config.yaml").read_text()
    assert "24 (every pair inside 4 groups of 4 frames of one task)" in (result.export / "README.md").read_text()


def test_bad_inputs_fail_before_training(datasets, tmp_path):
    stripped = tmp_path / "no-texts"
    shutil.copytree(datasets[0], stripped)
    (stripped / "meta" / "clipft.json").unlink()
    cases = [
        ({"data": DataConfig(datasets=[str(stripped)])}, ConfigError, "no task texts"),
        ({"data": DataConfig(datasets=[str(tmp_path / "missing")])}, ConfigError, "does not exist"),
        ({"model": ModelConfig(architecture="ViT-Q-99")}, ModelError, "not an open_clip architecture"),
        ({"model": ModelConfig(pretrained=str(tmp_path / "none.pt"))}, ModelError, "neither a checkpoint file"),
        ({"data": DataConfig(datasets=list(datasets), tasks=["door-open"])}, ConfigError, "door-open"),
        ({"data": DataConfig(datasets=list(datasets), group_size=1)}, ConfigError, "0 \\(off\\) or >= 2"),
        ({"data": DataConfig(datasets=list(datasets), group_size=3)}, ConfigError, "must divide the 16 frames"),
        (
            {"data": DataConfig(datasets=list(datasets), group_size=128), "pairs_per_step": 64},
            ConfigError,
            "fewer than data.group_size=128 training frames",
        ),
        ({"wise_ft": 0.0}, ConfigError, "wise_ft must be in \\(0, 1\\]"),
        ({"wise_ft": 0.5}, ConfigError, "give model.pretrained"),
        ({"signal_scale": 1.5}, ConfigError, "signal_scale must be in \\(0, 1\\]"),
    ]
    for changes, error, message in cases:
        output = tmp_path / f"run-{message.split()[0]}"
        with pytest.raises(error, match=message):
            train(smoke_config(datasets, output, **changes), progress_factory=Progress())
        assert not (output / "checkpoints").exists()


def test_mismatched_checkpoint_is_a_clear_error(datasets, tmp_path):
    result = train(smoke_config(datasets, tmp_path / "run"), progress_factory=Progress())
    wrong = ModelConfig(
        architecture="clipft-tiny-p32-224", pretrained=str(result.export / "open_clip_model.safetensors")
    )
    with pytest.raises(ModelError, match="cannot load"):
        train(smoke_config(datasets, tmp_path / "other", model=wrong), progress_factory=Progress())


def test_publish_dry_run_and_upload_calls(datasets, tmp_path, monkeypatch):
    from clipft.cli import main

    result = train(smoke_config(datasets, tmp_path / "run"), progress_factory=Progress())
    assert main(["publish", str(result.run), "--repo-id", "someone/tiny", "--dry-run"]) == 0
    calls = []

    class RecordingApi:
        def __getattr__(self, name):
            return lambda *args, **kwargs: calls.append((name, kwargs))

    import huggingface_hub

    monkeypatch.setattr(huggingface_hub, "HfApi", RecordingApi)
    assert main(["publish", str(result.run), "--repo-id", "someone/tiny"]) == 0
    upload = dict(calls)["upload_folder"]
    assert upload["repo_id"] == "someone/tiny" and upload["folder_path"] == str(result.export)
    assert calls[0][0] == "create_repo"


def test_evaluating_an_export_records_the_tables_in_its_model_card(datasets, tmp_path):
    from clipft.eval.config import ScorerConfig
    from clipft.eval.evaluate import evaluate

    result = train(smoke_config(datasets, tmp_path / "run"), progress_factory=Progress())
    model = ModelConfig(architecture="clipft-tiny-p16-112", pretrained=f"local-dir:{result.export}")
    suite = smoke_suite(
        tmp_path / "eval-smoke",
        [
            ScorerConfig(name="tiny", kind="clip", model=model),
            ScorerConfig(name="tiny near", kind="clip", model=model, signal_radius=0.03),
        ],
    )
    results = evaluate(suite, progress_factory=Progress())
    assert results["complete"] and results["model_cards"] == [str(result.export / "evaluations" / "eval-smoke.md")]
    card = (result.export / "README.md").read_text()
    section = card[card.index("## Evaluation") : card.index("## Training config")]
    assert "### eval-smoke" in section and "| drawer-open |" in section and "tiny near" in section
    suite.output, suite.record_in_model_card = str(tmp_path / "scratch"), False
    assert "model_cards" not in evaluate(suite, progress_factory=Progress())
    assert "scratch" not in (result.export / "README.md").read_text()


def test_a_cropped_run_records_its_crop_and_the_scorer_sees_what_training_saw(datasets, tmp_path):
    import glob
    import io
    import json

    import numpy as np
    import pandas as pd
    from PIL import Image

    from clipft.control.clip_scorer import ClipScorer
    from clipft.preprocess import crop_and_resize, preprocess_images
    from clipft.train.data import _decode

    crop = [8, 4, 56, 60]  # of the 64-px camera images
    model = ModelConfig(architecture="clipft-tiny-p16-112", image_crop=crop)
    result = train(smoke_config(datasets, tmp_path / "run", model=model), progress_factory=Progress())
    assert json.loads((result.export / "clipft.json").read_text())["image_crop"] == crop
    assert f"cropped to [left, top, right, bottom] = {crop}" in (result.export / "README.md").read_text()
    # loaded back through local-dir: the scorer applies the recorded crop without being told
    scorer = ClipScorer(
        ModelConfig(architecture="clipft-tiny-p16-112", pretrained=f"local-dir:{result.export}"), "open", "close"
    )
    assert scorer.crop == crop
    parquet = sorted(glob.glob(f"{datasets[0]}/data/*/*.parquet"))[0]
    png = pd.read_parquet(parquet, columns=["observation.image"])["observation.image"].iloc[3]["bytes"]
    camera = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    trained_on = _decode(png, 112, crop)  # (3, 112, 112): what the run trained on
    np.testing.assert_array_equal(preprocess_images(camera[None], 112, crop)[0].numpy(), trained_on)
    full = _decode(png, 112)
    assert not np.array_equal(full, trained_on)
    torch.testing.assert_close(scorer.encode(camera[None]), scorer.encode_pixels(torch.from_numpy(trained_on[None])))
    with pytest.raises(ModelError, match="reaches outside the 64x64"):
        crop_and_resize(Image.fromarray(camera), [0, 0, 80, 64], 112)
    with pytest.raises(ModelError, match="left < right"):
        ModelConfig(image_crop=[5, 0, 5, 10]).validate()


def test_wise_ft_exports_the_mix_of_the_initial_and_trained_weights(datasets, tmp_path):
    """The checkpoint keeps the trained weights; the export is (1 - w) x initial + w x trained, with its own A."""
    import safetensors.torch

    base = train(smoke_config(datasets, tmp_path / "base", threads=1), progress_factory=Progress())
    initial = ModelConfig(architecture="clipft-tiny-p16-112", pretrained=f"local-dir:{base.export}")
    tuned = train(smoke_config(datasets, tmp_path / "tuned", model=initial, threads=1), progress_factory=Progress())
    mixed = train(  # one thread: the same trained weights as ``tuned``, bit for bit
        smoke_config(datasets, tmp_path / "mixed", model=initial, wise_ft=0.25, threads=1), progress_factory=Progress()
    )
    weights = {
        name: safetensors.torch.load_file(run.export / "open_clip_model.safetensors")
        for name, run in (("initial", base), ("tuned", tuned), ("mixed", mixed))
    }
    moved = 0
    for key, tensor in weights["mixed"].items():
        if tensor.is_floating_point():
            expected = 0.75 * weights["initial"][key] + 0.25 * weights["tuned"][key]
            assert torch.equal(tensor, expected), key
            moved += not torch.equal(weights["initial"][key], weights["tuned"][key])
    assert moved > 0
    info = json.loads((mixed.export / "clipft.json").read_text())
    assert info["wise_ft"] == 0.25 and "wise_ft" not in json.loads((tuned.export / "clipft.json").read_text())
    assert "WiSE-FT" in (mixed.export / "README.md").read_text()
    assert set(info["held_out_text_accuracy"]) == {"drawer-open", "window-open"}


def test_signal_scale_re_exports_a_finished_run_with_a_smaller_signal_of_the_same_sign(datasets, tmp_path):
    """Resuming a finished run with signal_scale re-exports it: only ln_final's bias moves, each task's
    R1 - R2 shrinks by its recorded gain (mean = the target), and its sign on image pairs is kept."""
    import safetensors.torch

    from clipft.control.clip_scorer import ClipScorer
    from clipft.scoring import similarity_difference

    run = tmp_path / "run"
    plain = train(smoke_config(datasets, run, threads=1), progress_factory=Progress())
    before = safetensors.torch.load_file(plain.export / "open_clip_model.safetensors")
    source = ModelConfig(architecture="clipft-tiny-p16-112", pretrained=f"local-dir:{plain.export}")
    tasks = json.loads((plain.export / "clipft.json").read_text())["tasks"]
    unscaled = [ClipScorer(source, task["t1"], task["t2"]) for task in tasks]
    with pytest.raises(ConfigError, match="learning_rate"):  # what the run learns cannot change on resume
        train(smoke_config(datasets, run, resume=True, learning_rate=1.0), progress_factory=Progress())
    scaled = train(smoke_config(datasets, run, resume=True, threads=1, signal_scale=0.05), progress_factory=Progress())
    after = safetensors.torch.load_file(scaled.export / "open_clip_model.safetensors")
    changed = [key for key in before if not torch.equal(before[key], after[key])]
    assert changed == ["ln_final.bias"]
    info = json.loads((scaled.export / "clipft.json").read_text())["signal_scale"]
    assert info["target"] == 0.05 and math.isclose(sum(info["gains"].values()) / len(tasks), 0.05, rel_tol=1e-3)
    assert "signal_scale: 0.05" in (run / "config.yaml").read_text()
    generator = torch.Generator().manual_seed(0)
    images = torch.randint(0, 256, (64, 3, 112, 112), generator=generator, dtype=torch.uint8)
    features = unscaled[0].encode_pixels(images)
    for task, old in zip(tasks, unscaled, strict=True):
        new = ClipScorer(source, task["t1"], task["t2"])
        signal_before = similarity_difference(features[:32], features[32:], old.text_features)
        signal_after = similarity_difference(features[:32], features[32:], new.text_features)
        ratio = (signal_after / signal_before).median()
        assert math.isclose(ratio, info["gains"][task["name"]], rel_tol=0.2), task["name"]
        assert (torch.sign(signal_after) == torch.sign(signal_before)).float().mean() >= 0.9
