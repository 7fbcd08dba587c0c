"""Publishing a finalized dataset on the Hugging Face Hub."""

from __future__ import annotations

from pathlib import Path

from clipft.collect.dataset import DatasetMeta, repo_id_for


def push_dataset(root: Path, repo_id: str, private: bool = False) -> None:
    """Publish a finalized dataset with LeRobot's ``push_to_hub`` (card text from clipft's README.md)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    meta = DatasetMeta.read(root)
    dataset = LeRobotDataset(repo_id_for(meta.task), root=root)
    dataset.repo_id = repo_id
    card = (root / "README.md").read_text().split("---\n", 2)[-1]
    dataset.push_to_hub(tags=["clipft", "metaworld", meta.task], private=private, dataset_description=card)
