"""Publishing a finalized dataset on the Hugging Face Hub."""

from __future__ import annotations

from pathlib import Path

from clipft.collect.dataset import VIDEO_BACKEND, DatasetMeta, repo_id_for


def push_dataset(root: Path, repo_id: str, private: bool = False) -> None:
    """Publish a finalized dataset with LeRobot's ``push_to_hub``, whose card is LeRobot's with clipft's
    part (``model_cards/dataset.md``) as its description, as in the local README.md."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from clipft.collect.card import card_tags, dataset_description

    meta = DatasetMeta.read(root)
    dataset = LeRobotDataset(repo_id_for(meta.task), root=root, video_backend=VIDEO_BACKEND)
    dataset.repo_id = repo_id
    description = dataset_description(root, meta, dataset.num_frames, dataset.num_episodes)
    dataset.push_to_hub(tags=card_tags(meta), private=private, dataset_description=description)
