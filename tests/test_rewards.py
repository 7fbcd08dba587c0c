"""clipft as a LeRobot reward model: built by lerobot.rewards' own factory, checked against clipft score."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from conftest import Progress

import clipft.rewards  # noqa: F401  (registers the "clipft" reward type)
from clipft.tasks import TASKS

DRAWER = TASKS["drawer-open"]
WINDOW = TASKS["window-open"]


def write_export(folder: Path, tasks=(DRAWER,), crop=(), seed: int = 0) -> Path:
    """An export as ``clipft train`` writes it (open_clip config, safetensors, clipft.json) of a random tiny CLIP."""
    import safetensors.torch
    from open_clip.push_to_hf_hub import save_config_for_hf

    from clipft.models import ModelConfig, architecture_config, load_model

    torch.manual_seed(seed)
    model, *_ = load_model(ModelConfig(architecture="clipft-tiny-p16-112"))
    folder.mkdir(parents=True)
    state = {name: tensor.contiguous() for name, tensor in model.state_dict().items()}
    safetensors.torch.save_file(state, folder / "open_clip_model.safetensors")
    save_config_for_hf(model, folder / "open_clip_config.json", model_config=architecture_config("clipft-tiny-p16-112"))
    info = {
        "tasks": [{"name": task.name, "t1": task.t1, "t2": task.t2} for task in tasks],
        "held_out_text_accuracy": {task.name: 0.5 for task in tasks},
        "initialisation": "clipft-tiny-p16-112, random initialisation",
        "image_crop": list(crop),
        "steps": 0,
    }
    (folder / "clipft.json").write_text(json.dumps(info))
    return folder


def build(export: Path, **options):
    from lerobot.rewards.factory import make_reward_model, make_reward_model_config

    return make_reward_model(make_reward_model_config("clipft", pretrained_path=str(export), **options))


def pairs(frames: np.ndarray) -> dict[str, torch.Tensor]:
    """A LeRobot-style batch of consecutive frames: (N - 1, 2, 3, H, W) floats in [0, 1], as a dataset gives them."""
    images = torch.from_numpy(frames).permute(0, 3, 1, 2).float() / 255.0
    return {"observation.image": torch.stack([images[:-1], images[1:]], dim=1)}


def test_the_factory_builds_it_and_its_reward_is_the_scorers_signal(tmp_path):
    from lerobot.rewards.factory import make_reward_pre_post_processors

    from clipft.models import ModelConfig
    from clipft.rewards import ClipftConfig, ClipftRewardModel
    from clipft.score import ProgressModel

    export = write_export(tmp_path / "export", crop=(4, 2, 60, 58))
    reward_model = build(export)
    assert isinstance(reward_model, ClipftRewardModel) and isinstance(reward_model.config, ClipftConfig)
    assert (reward_model.config.t1, reward_model.config.t2) == (DRAWER.t1, DRAWER.t2)  # the export's one task
    assert reward_model.config.observation_delta_indices == [-1, 0] and not reward_model.is_trainable
    frames = np.random.default_rng(0).integers(0, 256, (7, 64, 64, 3), dtype=np.uint8)
    expected = ProgressModel(ModelConfig(architecture=f"local-dir:{export}"), DRAWER.t1, DRAWER.t2).score_episode(
        frames
    )
    preprocessor, postprocessor = make_reward_pre_post_processors(reward_model.config)
    reward = postprocessor(reward_model.compute_reward(preprocessor(pairs(frames))))
    assert reward.shape == (6,) and reward.device.type == "cpu"
    np.testing.assert_allclose(reward.numpy(), expected.signal[1:], rtol=1e-4, atol=1e-5)
    assert np.abs(expected.signal[1:]).min() > 1e-3  # a real signal, not zeros
    uint8 = torch.from_numpy(frames).permute(0, 3, 1, 2)
    same = reward_model.compute_reward({"observation.image": torch.stack([uint8[:-1], uint8[1:]], dim=1)})
    np.testing.assert_allclose(same.numpy(), reward.numpy(), atol=1e-6)
    padded = pairs(frames) | {"observation.image_is_pad": torch.tensor([[True, False]] + [[False, False]] * 5)}
    assert reward_model.compute_reward(padded)[0] == 0 and reward_model.compute_reward(padded)[1] == reward[1]
    swapped = build(export, t1=DRAWER.t2, t2=DRAWER.t1).compute_reward(pairs(frames))
    np.testing.assert_allclose(swapped.numpy(), -reward.numpy(), atol=1e-5)


def test_save_pretrained_from_pretrained_and_push_to_hub_round_trip(tmp_path, monkeypatch):
    import huggingface_hub
    import lerobot.utils.hub

    export = write_export(tmp_path / "export", tasks=(DRAWER, WINDOW))
    reward_model = build(export, task="window-open")
    frames = np.random.default_rng(1).integers(0, 256, (4, 48, 48, 3), dtype=np.uint8)
    reward = reward_model.compute_reward(pairs(frames))
    saved = tmp_path / "saved"
    reward_model.save_pretrained(saved)
    assert {"config.json", "model.safetensors", "README.md"} <= {path.name for path in saved.iterdir()}
    assert json.loads((saved / "config.json").read_text())["type"] == "clipft"
    card = (saved / "README.md").read_text()
    assert WINDOW.t1 in card and "reward-model" in card and "| drawer-open |" in card and "0.500" in card
    assert "not recognized" not in card
    reloaded = build(saved)
    assert (reloaded.config.t1, reloaded.config.task) == (WINDOW.t1, "window-open")
    torch.testing.assert_close(reloaded.compute_reward(pairs(frames)), reward)
    other_task = build(saved, task="drawer-open")
    assert other_task.config.t1 == DRAWER.t1
    assert not torch.allclose(other_task.compute_reward(pairs(frames)), reward)

    # a Hub repo id goes through huggingface_hub's snapshot download
    fetched = []
    monkeypatch.setattr(huggingface_hub, "snapshot_download", lambda **kwargs: fetched.append(kwargs) or str(export))
    from_hub = build(Path("someone/clipft-tiny"), task="drawer-open", pretrained_revision="v1")
    assert fetched[0]["repo_id"] == "someone/clipft-tiny" and fetched[0]["revision"] == "v1"
    torch.testing.assert_close(from_hub.compute_reward(pairs(frames)), other_task.compute_reward(pairs(frames)))

    uploads = []

    class RecordingApi:
        def __init__(self, *args, **kwargs):
            pass

        def create_repo(self, repo_id, **kwargs):
            return type("Repo", (), {"repo_id": repo_id})

        def upload_folder(self, folder_path, **kwargs):
            uploads.append((sorted(path.name for path in Path(folder_path).iterdir()), kwargs))

    monkeypatch.setattr(lerobot.utils.hub, "HfApi", RecordingApi)
    reward_model.push_to_hub("someone/clipft-reward")
    names, upload = uploads[0]
    assert names == ["README.md", "config.json", "model.safetensors"] and upload["repo_id"] == "someone/clipft-reward"


def test_bad_input_is_one_clear_error(tmp_path):
    from lerobot.rewards.factory import make_reward_model_config

    export = write_export(tmp_path / "export", tasks=(DRAWER, WINDOW))
    with pytest.raises(ValueError, match="trained on 2 tasks .*drawer-open, window-open.*task=NAME"):
        build(export)
    with pytest.raises(ValueError, match="unknown task 'levitate'"):
        build(export, task="levitate")
    with pytest.raises(ValueError, match="both t1 and t2"):
        build(export, t1="open it")
    with pytest.raises(ValueError, match="must differ"):
        build(export, t1="open it", t2="open it")
    with pytest.raises(ValueError, match="no architecture"):
        from lerobot.rewards.factory import make_reward_model

        make_reward_model(make_reward_model_config("clipft", t1="a", t2="b"))
    with pytest.raises(FileNotFoundError, match="neither a clipft export"):
        build(tmp_path)
    reward_model = build(export, task="drawer-open")
    with pytest.raises(ValueError, match=r"\(B, 2, 3, H, W\).*delta_timestamps"):
        reward_model.compute_reward({"observation.image": torch.zeros(3, 3, 32, 32)})
    with pytest.raises(KeyError, match="no 'observation.image'"):
        reward_model.compute_reward({"observation.images.top": torch.zeros(3, 2, 3, 32, 32)})


def test_every_card_template_renders(tmp_path):
    """model_cards/ holds the templates clipft fills in; each renders with huggingface_hub's ModelCard."""
    from huggingface_hub import ModelCard

    from clipft.collect.card import dataset_card
    from clipft.train.export import MODEL_CARD_TEMPLATE

    templates = {path.name for path in (Path(__file__).resolve().parents[1] / "model_cards").glob("*.md")}
    assert templates == {"checkpoint.md", "reward_model.md", "dataset.md"}
    assert MODEL_CARD_TEMPLATE.name == "checkpoint.md" and MODEL_CARD_TEMPLATE.is_file()
    reward_card = build(write_export(tmp_path / "export")).generate_model_card(None, "clipft", None, ["x"])
    assert isinstance(reward_card, ModelCard) and reward_card.data.library_name == "lerobot"
    assert "R1 - R2" in reward_card.text and DRAWER.t2 in reward_card.text
    assert callable(dataset_card)  # rendered in test_collect_metaworld (the card of a collected dataset)


@pytest.mark.metaworld
def test_a_trained_export_through_lerobots_factory_matches_clipft_score_on_a_clipft_dataset(tmp_path):
    """The issue's check: a small trained export, a clipft dataset read by LeRobotDataset with the config's
    delta indices, rewards equal to ``clipft score``'s signal frame by frame (0 at each episode's first)."""
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset, LeRobotDatasetMetadata
    from lerobot.rewards.factory import make_reward_pre_post_processors

    from clipft.collect.collector import collect
    from clipft.collect.config import CollectConfig
    from clipft.models import ModelConfig
    from clipft.score.command import score
    from clipft.score.config import ScoreConfig
    from clipft.train.config import DataConfig, TrainConfig
    from clipft.train.trainer import train

    data = tmp_path / "data"
    collect(
        CollectConfig(task="drawer-open", samples=40, output=str(data), image_size=64, episode_steps=150),
        progress_factory=Progress(),
    )
    dataset_root = data / "drawer-open"
    run = train(
        TrainConfig(
            output=str(tmp_path / "run"),
            model=ModelConfig(architecture="clipft-tiny-p16-112"),
            data=DataConfig(datasets=[str(dataset_root)], validation_fraction=0),
            steps=4,
            pairs_per_step=8,
            warmup_steps=1,
            eval_every=4,
            checkpoint_every=4,
            cpu=True,
        )
    )
    reward_model = build(run.export)  # the export's one task: drawer-open
    scored = score(
        ScoreConfig(
            source=str(dataset_root),
            model=ModelConfig(architecture=f"local-dir:{run.export}"),
            output=str(tmp_path / "score"),
            plots=0,
        )
    )
    expected = pd.read_csv(scored.output / "scores.csv")

    metadata = LeRobotDatasetMetadata("clipft/metaworld-drawer-open", root=dataset_root)
    dataset = LeRobotDataset(
        "clipft/metaworld-drawer-open",
        root=dataset_root,
        delta_timestamps=resolve_delta_timestamps(reward_model.config, metadata),
        video_backend="pyav",
    )
    preprocessor, postprocessor = make_reward_pre_post_processors(reward_model.config)
    rewards, episodes, frames = [], [], []
    for batch in torch.utils.data.DataLoader(dataset, batch_size=16):
        rewards.append(postprocessor(reward_model.compute_reward(preprocessor(batch))))
        episodes.append(batch["episode_index"])
        frames.append(batch["frame_index"])
    got = pd.DataFrame(
        {
            "episode_index": torch.cat(episodes).numpy(),
            "frame_index": torch.cat(frames).numpy(),
            "reward": torch.cat(rewards).numpy(),
        }
    )
    both = expected.merge(got, on=["episode_index", "frame_index"], validate="one_to_one")
    assert len(both) == len(expected) == metadata.total_frames == 40
    first = both["frame_index"] == 0
    assert (both.loc[first, "reward"] == 0).all() and both.loc[first, "signal"].isna().all()
    np.testing.assert_allclose(both.loc[~first, "reward"], both.loc[~first, "signal"], rtol=1e-4, atol=1e-5)
    assert both.loc[~first, "reward"].abs().max() > 1e-3
