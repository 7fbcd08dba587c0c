"""Describing a dataset: the dataset card (README.md and the y histogram) and ``clipft info``'s summary."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clipft.collect.dataset import FEATURE_DOCS, REARRANGE_FEATURE_DOCS, DatasetMeta, repo_id_for, repo_id_from_root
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

    from clipft.tasks import REARRANGE_TASKS

    rearrange = meta.task in REARRANGE_TASKS
    docs = {**FEATURE_DOCS, **REARRANGE_FEATURE_DOCS} if rearrange else FEATURE_DOCS
    feature_rows = "\n".join(f"| `{key}` | {doc} |" for key, doc in docs.items())
    view_flags = ""
    if meta.view_size:
        view_flags = f" --view-size {meta.view_size}" + (f" --view-crop '{meta.view_crop}'" if meta.view_crop else "")
    source = "clipft's simulated twin of the paper's real-robot task" if rearrange else "MetaWorld's"
    spread = coverage_of(samples)
    coverage_rows = "\n".join(
        f"| {low:.3f} .. {high:.3f} | {towards_count} | {away_count} |"
        for low, high, towards_count, away_count in zip(
            spread.bin_edges[:-1], spread.bin_edges[1:], spread.towards_per_bin, spread.away_per_bin, strict=True
        )
    )
    towards_count = int(towards.sum())
    card = f"""---
license: apache-2.0
task_categories:
- robotics
tags:
- LeRobot
- clipft
- {"clipft-sim" if rearrange else "metaworld"}
configs:
- config_name: default
  data_files: data/*/*.parquet
---

# clipft {"simulated" if rearrange else "MetaWorld"} dataset: {meta.task}

Thresholded (image, y) samples of {source} `{meta.env_id}` for fine-tuning CLIP on motions
(paper: "CLIP feature-based randomized control using images and text for multiple tasks and
robots", Algorithm 1). A sample at rollout step k is kept only when |y[k] - y[k-1]| > delta_y,
with y = -||target - object||.

| | |
|---|---|
| task | `{meta.task}` (`{meta.env_id}`) |
| T1 (instruction) | {meta.t1} |
| T2 (opposite) | {meta.t2} |
| delta_y | {meta.delta_y} m |
| camera / image size | {meta.camera} / {meta.describe_images()} |
| success rule | handle within {meta.success_distance} m of its target along axes {meta.success_axes} |
| samples / episodes | {total_frames} / {total_episodes} |
| samples moving towards / away from the goal | {towards_count} / {len(y) - towards_count} |
| y range | {f"{y.min():.3f} .. {y.max():.3f} m" if len(y) else "-"} |
| seed | {meta.seed} |
| clipft version | {meta.clipft_version} |

![distribution of y](y_histogram.png)

Samples per distance bin and direction (pairs of both orderings exist wherever both counts are non-zero):

| y bin (m) | towards the goal | away from the goal |
|---|---|---|
{coverage_rows}

## Load it

```python
from lerobot.datasets.lerobot_dataset import LeRobotDataset
dataset = LeRobotDataset("{repo_id_from_root(root)}", root="{root}")
```

clipft's metadata (texts, threshold, camera, seeds, the resolved collection config) is in
`meta/clipft.json`.

## Features

| key | meaning |
|---|---|
{feature_rows}

Reproduce: `clipft collect --task {meta.task} --samples {meta.samples_target} --threshold {meta.delta_y} --camera {meta.camera} --image-size {meta.image_size} --seed {meta.seed}{view_flags}`
"""
    path = root / "README.md"
    path.write_text(card)
    return path


def summarise(root: Path) -> str:
    """A human-readable summary of a dataset, loaded through plain lerobot (as users will)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    meta = DatasetMeta.read(root)
    check_dataset(root)
    dataset = LeRobotDataset(repo_id_for(meta.task), root=root)
    samples = load_samples(root, ["y", "y_previous", "success"])
    y = samples["y"].reshape(-1)
    spread = coverage_of(samples)
    towards = spread.towards
    first = dataset[0]
    lines = [
        f"{root}: LeRobot {dataset.meta.info['codebase_version']} dataset '{dataset.repo_id}'",
        f"  task {meta.task} ({meta.env_id}); T1 = {meta.t1!r}; T2 = {meta.t2!r}",
        f"  {dataset.num_frames} samples in {dataset.num_episodes} episodes (target M = {meta.samples_target}); delta_y = {meta.delta_y} m",
        f"  y from {y.min():.3f} to {y.max():.3f} m; {towards} samples moved towards the goal, {len(y) - towards} away; "
        f"{int(samples['success'].sum())} at success",
        f"  both directions present in {spread.bins_with_both_directions}/{len(spread.towards_per_bin)} equal-width bins of y; "
        f"towards per bin {spread.towards_per_bin}, away per bin {spread.away_per_bin}",
        f"  camera {meta.camera}, {meta.describe_images()}; seed {meta.seed}; clipft {meta.clipft_version}",
        "  features: "
        + ", ".join(f"{key} {tuple(value.shape)}" for key, value in first.items() if hasattr(value, "shape")),
        f"  card: {root / 'README.md'}; y histogram: {root / 'y_histogram.png'}",
    ]
    return "\n".join(lines)
