"""Describing a dataset: the dataset card (README.md and the y histogram) and ``clipft info``'s summary."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clipft.collect.dataset import (
    FEATURE_DOCS,
    REARRANGE_FEATURE_DOCS,
    VIDEO_BACKEND,
    DatasetMeta,
    repo_id_for,
    repo_id_from_root,
)
from clipft.collect.integrity import check_dataset
from clipft.collect.samples import coverage_of, load_samples


def write_card(root: Path, meta: DatasetMeta, total_frames: int, total_episodes: int) -> Path:
    """Write the dataset card README.md and the y-coverage histogram beside the data."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    samples = load_samples(root, ["y", "y_previous", "success"])
    y = samples["y"].reshape(-1)
    towards = (samples["y"] - samples["y_previous"]).reshape(-1) > 0
    figure, axis = plt.subplots(figsize=(6, 3.2), dpi=100)
    if len(y):
        bins = np.linspace(y.min(), max(y.max(), y.min() + 1e-6), 31)
        axis.hist([y[towards], y[~towards]], bins=bins, stacked=True, label=["towards the goal", "away from the goal"])
        axis.legend()
    axis.set_xlabel("y = -distance of the handle to its goal (m)")
    axis.set_ylabel("samples")
    axis.set_title(f"{meta.task}: {len(y)} samples")
    figure.tight_layout()
    histogram = root / "y_histogram.png"
    figure.savefig(histogram)
    plt.close(figure)

    card = dataset_card(root, meta, total_frames, total_episodes, samples)
    path = root / "README.md"
    card.save(str(path))
    return path


DATASET_TEMPLATE = Path(__file__).resolve().parents[1] / "model_cards" / "dataset.md"
"""clipft's part of a dataset card: ``model_cards/dataset.md`` at the top of the repository."""
CARD_TAGS = ["clipft"]


def dataset_description(root: Path, meta: DatasetMeta, total_frames: int, total_episodes: int, samples=None) -> str:
    """clipft's part of the card (``model_cards/dataset.md``, a Jinja template): the task, its texts and
    threshold, the y coverage, loading, the features and the command that reproduces the dataset."""
    import jinja2

    from clipft.tasks import REARRANGE_TASKS

    samples = samples if samples is not None else load_samples(root, ["y", "y_previous", "success"])
    y = samples["y"].reshape(-1)
    towards = int(((samples["y"] - samples["y_previous"]).reshape(-1) > 0).sum())
    rearrange = meta.task in REARRANGE_TASKS
    docs = {**FEATURE_DOCS, **REARRANGE_FEATURE_DOCS} if rearrange else FEATURE_DOCS
    view_flags = ""
    if meta.view_size:
        view_flags = f" --view-size {meta.view_size}" + (f" --view-crop '{meta.view_crop}'" if meta.view_crop else "")
    perturbation_flags = "".join(f" --perturbation.{kind} {level}" for kind, level in meta.perturbation.items())
    spread = coverage_of(samples)
    template = jinja2.Environment(keep_trailing_newline=True).from_string(DATASET_TEMPLATE.read_text())
    return template.render(
        rearrange=rearrange,
        source="clipft's simulated twin of the paper's real-robot task" if rearrange else "MetaWorld's",
        task=meta.task,
        env_id=meta.env_id,
        t1=meta.t1,
        t2=meta.t2,
        delta_y=meta.delta_y,
        camera=meta.camera,
        images=meta.describe_images(),
        image_size=meta.image_size,
        success_distance=meta.success_distance,
        success_axes=meta.success_axes,
        total_frames=total_frames,
        total_episodes=total_episodes,
        towards=towards,
        away=len(y) - towards,
        y_range=f"{y.min():.3f} .. {y.max():.3f} m" if len(y) else "-",
        seed=meta.seed,
        clipft_version=meta.clipft_version,
        coverage=list(
            zip(spread.bin_edges[:-1], spread.bin_edges[1:], spread.towards_per_bin, spread.away_per_bin, strict=True)
        ),
        repo_id=repo_id_from_root(root),
        root=str(root),
        features=list(docs.items()),
        samples_target=meta.samples_target,
        view_flags=view_flags,
        perturbation=meta.describe_perturbation(),
        perturbation_flags=perturbation_flags,
        behaviour_flags=behaviour_flags(meta.config),
    )


def behaviour_flags(config: dict) -> str:
    """The flags of the recorded collection config's episode steps and behaviour knobs that differ from
    the defaults, so the card's reproduce line rebuilds the same rollouts (e.g. datasets/rearrange.yaml's
    30-step rollouts that reverse within 3 cm)."""
    from dataclasses import asdict

    from clipft.collect.config import CollectConfig, rollout_knobs

    defaults = rollout_knobs(asdict(CollectConfig()))
    return "".join(f" {flag} {value}" for flag, value in rollout_knobs(config).items() if value != defaults[flag])


def card_tags(meta: DatasetMeta) -> list[str]:
    """The card's tags beside LeRobot's own: clipft, the scene and the task."""
    from clipft.tasks import REARRANGE_TASKS

    return [*CARD_TAGS, "clipft-sim" if meta.task in REARRANGE_TASKS else "metaworld", meta.task]


def dataset_card(root: Path, meta: DatasetMeta, total_frames: int, total_episodes: int, samples=None):
    """The dataset card: LeRobot's own (``create_lerobot_dataset_card``: its template, metadata header and
    ``meta/info.json``) with clipft's part as its description."""
    from lerobot.datasets.io_utils import load_info
    from lerobot.datasets.utils import create_lerobot_dataset_card

    return create_lerobot_dataset_card(
        tags=card_tags(meta),
        dataset_info=load_info(root),
        license="apache-2.0",
        dataset_description=dataset_description(root, meta, total_frames, total_episodes, samples),
    )


def summarise(root: Path) -> str:
    """A human-readable summary of a dataset, loaded through plain lerobot (as users will)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    meta = DatasetMeta.read(root)
    check_dataset(root)
    dataset = LeRobotDataset(repo_id_for(meta.task), root=root, video_backend=VIDEO_BACKEND)
    samples = load_samples(root, ["y", "y_previous", "success"])
    y = samples["y"].reshape(-1)
    spread = coverage_of(samples)
    towards = spread.towards
    first = dataset[0]
    lines = [
        f"{root}: LeRobot {dataset.meta.info.codebase_version} dataset '{dataset.repo_id}'",
        f"  task {meta.task} ({meta.env_id}); T1 = {meta.t1!r}; T2 = {meta.t2!r}",
        f"  {dataset.num_frames} samples in {dataset.num_episodes} episodes (target M = {meta.samples_target}); delta_y = {meta.delta_y} m",
        f"  y from {y.min():.3f} to {y.max():.3f} m; {towards} samples moved towards the goal, {len(y) - towards} away; "
        f"{int(samples['success'].sum())} at success",
        f"  both directions present in {spread.bins_with_both_directions}/{len(spread.towards_per_bin)} equal-width bins of y; "
        f"towards per bin {spread.towards_per_bin}, away per bin {spread.away_per_bin}",
        f"  camera {meta.camera}, {meta.describe_images()}; seed {meta.seed}; clipft {meta.clipft_version}",
        f"  domain randomisation of the images: {meta.describe_perturbation()}",
        "  features: "
        + ", ".join(f"{key} {tuple(value.shape)}" for key, value in first.items() if hasattr(value, "shape")),
        f"  card: {root / 'README.md'}; y histogram: {root / 'y_histogram.png'}",
    ]
    return "\n".join(lines)
