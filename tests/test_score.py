"""clipft score: the scoring API, its sources (dataset, video, folder) and the command, on data made here."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import Progress

from clipft.cli import main
from clipft.control.clip_scorer import ClipScorer
from clipft.errors import ConfigError
from clipft.models import ModelConfig
from clipft.score import ProgressModel
from clipft.score.command import score, spearman
from clipft.score.config import ScoreConfig
from clipft.score.sources import SourceError
from clipft.tasks import TASKS

DRAWER = TASKS["drawer-open"]


@pytest.fixture(scope="module")
def model_config(tiny_weights) -> ModelConfig:
    return ModelConfig(architecture="clipft-tiny-p16-112", pretrained=tiny_weights)


def brightening(count: int = 12, size: int = 48) -> np.ndarray:
    """A smooth sequence: a grey square that grows brighter frame by frame."""
    frames = np.zeros((count, size, size, 3), dtype=np.uint8)
    for index in range(count):
        frames[index, size // 4 : 3 * size // 4, size // 4 : 3 * size // 4] = 40 + 15 * index
    return frames


def write_frames(folder: Path, frames: np.ndarray) -> Path:
    from PIL import Image

    folder.mkdir(parents=True)
    for index, frame in enumerate(frames):
        Image.fromarray(frame).save(folder / f"frame_{index:04d}.png")
    return folder


def write_video(path: Path, frames: np.ndarray) -> Path:
    import av

    with av.open(str(path), "w") as container:
        stream = container.add_stream("mpeg4", rate=10)
        stream.width, stream.height, stream.pix_fmt = frames.shape[2], frames.shape[1], "yuv420p"
        for frame in frames:
            container.mux(stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")))
        container.mux(stream.encode())
    return path


def test_pairs_and_episodes_give_the_closed_loop_scorers_signal(model_config):
    model = ProgressModel(model_config, DRAWER.t1, DRAWER.t2, batch_size=5)
    frames = np.random.default_rng(0).integers(0, 256, (9, 64, 64, 3), dtype=np.uint8)
    scores = model.score_episode(frames)
    closed_loop = ClipScorer(model_config, DRAWER.t1, DRAWER.t2)
    expected = [np.nan]
    for before, now in zip(frames[:-1], frames[1:], strict=True):
        closed_loop.reset(type("Seen", (), {"images": before[None]}))
        expected.append(closed_loop.signal(type("Seen", (), {"images": now[None]}))[0])
    np.testing.assert_allclose(scores.signal, expected, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(scores.progress, np.concatenate([[0], np.cumsum(expected[1:])]), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(scores.signal[1:], scores.similarities[1:, 0] - scores.similarities[1:, 1], atol=1e-6)
    np.testing.assert_allclose(model.score_pairs(frames[:-1], frames[1:]), scores.signal[1:], rtol=1e-4, atol=1e-5)
    swapped = ProgressModel(model_config, DRAWER.t2, DRAWER.t1).score_episode(frames)
    np.testing.assert_allclose(swapped.signal[1:], -scores.signal[1:], rtol=1e-4, atol=1e-5)
    with pytest.raises(ValueError, match="as many frames"):
        model.score_pairs(frames[:2], frames[:3])
    with pytest.raises(ValueError, match="uint8"):
        model.encode(frames.astype(np.float32))
    with pytest.raises(ValueError, match="different"):
        ProgressModel(model_config, "open", "open")


def test_a_folder_of_frames_scores_one_episode_and_writes_everything(model_config, tmp_path):
    folder = write_frames(tmp_path / "frames", brightening())
    cfg = ScoreConfig(source=str(folder), model=model_config, task="drawer-open", output=str(tmp_path / "out"))
    result = score(cfg, progress_factory=Progress())
    scores = pd.read_csv(result.output / "scores.csv")
    assert list(scores.columns) == ["episode_index", "frame_index", "signal", "progress", "y"]
    assert len(scores) == 12 and scores["y"].isna().all() and np.isnan(scores["signal"][0])
    summary = json.loads((result.output / "summary.json").read_text())
    assert summary["correlated_with"] == "frame order" and summary["texts_from"] == "task drawer-open"
    assert summary["value_order_correlation"] == pytest.approx(spearman(scores["progress"].to_numpy(), np.arange(12)))
    # a smooth change moves the features one way: progress is monotonic, with the sign of the texts' order
    assert abs(summary["value_order_correlation"]) > 0.9
    assert (result.output / "progress_0.png").stat().st_size > 1000
    swapped = score(
        ScoreConfig(source=str(folder), model=model_config, t1=DRAWER.t2, t2=DRAWER.t1, output=str(tmp_path / "sw")),
        progress_factory=Progress(),
    )
    assert swapped.summary["value_order_correlation"] == pytest.approx(-summary["value_order_correlation"], abs=1e-6)


def test_a_video_decodes_with_pyav_and_scores_its_frames(model_config, tmp_path):
    video = write_video(tmp_path / "clip.mp4", brightening(count=8, size=64))
    result = score(
        ScoreConfig(source=str(video), model=model_config, task="drawer-open", output=str(tmp_path / "out")),
        progress_factory=Progress(),
    )
    assert result.summary["source_kind"] == "video" and result.summary["frames"] == 8
    assert len(pd.read_csv(result.output / "scores.csv")) == 8


def test_bad_sources_fail_with_one_clear_line_and_write_nothing(model_config, tmp_path):
    folder = write_frames(tmp_path / "frames", brightening(count=3))
    broken = tmp_path / "broken.mp4"
    broken.write_bytes(b"not a video" * 20)
    cases = [
        (dict(source=str(folder)), ConfigError, "--task NAME .* or --t1"),  # no texts
        (dict(source=str(broken), task="drawer-open"), SourceError, f"video {broken} cannot be decoded"),
        (dict(source=str(folder), task="drawer-open", image_key="observation.image"), SourceError, "for LeRobot"),
        (dict(source=str(tmp_path / "missing"), task="drawer-open"), SourceError, "does not exist"),
        (dict(source=str(folder), t1="open"), ConfigError, "both --t1 and --t2"),
    ]
    for changes, error, message in cases:
        output = tmp_path / "out"
        with pytest.raises(error, match=message):
            score(ScoreConfig(model=model_config, output=str(output), **changes), progress_factory=Progress())
        assert not output.exists()
        assert sorted(path.name for path in tmp_path.iterdir()) == ["broken.mp4", "frames"]  # no staging folder left
    (tmp_path / "taken").mkdir()
    (tmp_path / "taken" / "x").write_text("")
    with pytest.raises(ConfigError, match="already exists"):
        score(ScoreConfig(source=str(folder), task="drawer-open", model=model_config, output=str(tmp_path / "taken")))


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    """A tiny collected drawer-open dataset (64 px) with its meta/clipft.json."""
    from clipft.collect.collector import collect
    from clipft.collect.config import CollectConfig

    output = tmp_path_factory.mktemp("data")
    collect(
        CollectConfig(task="drawer-open", samples=40, output=str(output), image_size=64, episode_steps=100),
        progress_factory=Progress(),
    )
    return output / "drawer-open"


@pytest.mark.metaworld
def test_a_clipft_dataset_scores_against_its_own_texts_and_y(model_config, dataset, tmp_path, capsys):
    from clipft.collect.samples import load_samples

    code = main(
        [
            "score",
            str(dataset),
            "--model.architecture=clipft-tiny-p16-112",
            f"--model.pretrained={model_config.pretrained}",
            "--output",
            str(tmp_path / "out"),
            "--plots=1",
        ]
    )
    assert code == 0, capsys.readouterr().err
    assert "value-order correlation (Spearman of progress with y" in capsys.readouterr().out
    scores = pd.read_csv(tmp_path / "out" / "scores.csv")
    stored = load_samples(dataset, ["episode_index", "frame_index", "y"])
    assert len(scores) == len(stored["y"])
    order = np.lexsort((stored["frame_index"], stored["episode_index"]))
    np.testing.assert_allclose(scores["y"], stored["y"].reshape(-1)[order], rtol=1e-6)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["t1"] == DRAWER.t1 and summary["texts_from"] == "meta/clipft.json"
    assert summary["episodes"] == len(set(stored["episode_index"].tolist()))
    first = scores[scores["episode_index"] == scores["episode_index"][0]]
    assert summary["per_episode"][0]["value_order_correlation"] == pytest.approx(
        spearman(first["progress"].to_numpy(), first["y"].to_numpy())
    )
    assert sorted(path.name for path in (tmp_path / "out").glob("*.png")) == [
        f"progress_{scores['episode_index'][0]}.png"
    ]


@pytest.mark.metaworld
def test_an_unknown_image_key_lists_the_datasets_keys(model_config, dataset, tmp_path, capsys):
    output = tmp_path / "out"
    code = main(["score", str(dataset), "--image-key", "observation.images.top", "--output", str(output)])
    assert code == 2 and not output.exists()
    assert "unknown image key 'observation.images.top'; its image keys: observation.image" in capsys.readouterr().err


def test_the_score_benchmark_reports_scoring_beside_the_encoder_only_rate():
    from clipft.bench import measure_score

    result = measure_score("clipft-tiny-p16-112", frames=8, batch_size=4, repeats=1, envs=2)
    assert result["frames"] == 8 and result["encoder_only_images_per_s"] > 0 and result["command_frames_per_s"] > 0
    assert result["over_encoder_only"] == pytest.approx(
        result["scoring_frames_per_s"] / result["encoder_only_images_per_s"]
    )
    assert result["vector_envs"] == 2 and result["vector_rewards_per_s"] > 0
    assert result["vector_over_encoder_only"] == pytest.approx(
        result["vector_rewards_per_s"] / result["vector_encoder_only_images_per_s"]
    )
    repeated = measure_score("clipft-tiny-p16-112", frames=8, batch_size=4, repeats=2)
    assert repeated["repeats"] == 2 and repeated["over_encoder_only_per_cpu_second"] > 0


def test_a_video_stored_image_key_of_a_lerobot_dataset_is_decoded_by_episode(model_config, tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from clipft.score.sources import open_source

    features = {
        "observation.images.top": {"dtype": "video", "shape": (32, 32, 3), "names": ["height", "width", "channel"]},
        "observation.images.side": {"dtype": "video", "shape": (32, 32, 3), "names": ["height", "width", "channel"]},
        "observation.state": {"dtype": "float32", "shape": (1,), "names": None},
    }
    root = tmp_path / "videos"
    dataset = LeRobotDataset.create(repo_id="local/videos", fps=10, root=root, features=features, use_videos=True)
    for episode in range(2):
        for index in range(6):
            frame = np.full((32, 32, 3), 20 * index + 100 * episode, np.uint8)
            dataset.add_frame(
                {
                    "observation.images.top": frame,
                    "observation.images.side": 255 - frame,
                    "observation.state": np.array([index], np.float32),
                    "task": "move",
                }
            )
        dataset.save_episode()
    dataset.finalize()
    with pytest.raises(SourceError, match="several image keys; choose one with --image-key"):
        open_source(str(root))
    episodes = list(open_source(str(root), "observation.images.top").episodes())
    assert [episode.index for episode in episodes] == [0, 1]
    for episode in episodes:
        expected = 20 * np.arange(6) + 100 * episode.index
        assert episode.frames.shape == (6, 32, 32, 3) and episode.y is None
        np.testing.assert_allclose(episode.frames[:, 16, 16].mean(axis=1), expected, atol=8)  # lossy video
    result = score(
        ScoreConfig(
            source=str(root),
            image_key="observation.images.top",
            model=model_config,
            task="drawer-open",
            output=str(tmp_path / "out"),
        ),
        progress_factory=Progress(),
    )
    assert result.summary["frames"] == 12 and result.summary["correlated_with"] == "frame order"
