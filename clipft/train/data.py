"""Frames of clipft datasets as in-memory tensors, the episode split, and the pair sampler.

Images are decoded once and resized to the model's input size by ``clipft.preprocess`` (an
antialiased bicubic filter within 2 grey levels of the PIL filter of open_clip's validation
transform), and kept as uint8; normalisation happens per batch. So a model sees the same pixels
in training, in ``clipft eval`` and in ``clipft score``.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from clipft.collect.dataset import CLIPFT_META, IMAGE_KEY, VIDEO_BACKEND, DatasetMeta
from clipft.collect.integrity import check_dataset
from clipft.errors import ConfigError


@dataclass
class TaskFrames:
    """All frames of one task (possibly from several datasets) and its texts."""

    name: str
    t1: str
    t2: str
    images: torch.Tensor
    """uint8 (N, 3, S, S) at the model's input size."""
    y: torch.Tensor
    """float64 (N,): y = -distance of the handle to its goal."""
    episodes: torch.Tensor
    """int64 (N,): episode key, unique across the task's datasets."""
    columns: dict[str, torch.Tensor] = field(default_factory=dict)
    """Further dataset columns asked for (``load_task_frames(columns=...)``), float64 (N, width)."""

    def subset(self, mask: torch.Tensor) -> TaskFrames:
        return TaskFrames(
            self.name,
            self.t1,
            self.t2,
            self.images[mask],
            self.y[mask],
            self.episodes[mask],
            {name: values[mask] for name, values in self.columns.items()},
        )

    def __len__(self) -> int:
        return len(self.y)


def resolve_dataset_root(source: str) -> Path:
    """A local dataset folder, or a Hub dataset id downloaded with lerobot (meta/clipft.json included)."""
    path = Path(source)
    if path.exists():
        if not (path / "meta" / "info.json").is_file():
            raise ConfigError(f"dataset {source}: not a LeRobot dataset (meta/info.json missing)")
        return path
    if source.count("/") != 1 or source.startswith((".", "/")):
        raise ConfigError(f"dataset {source!r} does not exist (give a clipft dataset folder or a Hub id ORG/NAME)")
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    try:
        dataset = LeRobotDataset(source, video_backend=VIDEO_BACKEND)
    except Exception as error:  # network, missing repo, ...
        raise ConfigError(
            f"dataset {source!r}: not a local folder, and loading it from the Hub failed: {error}"
        ) from error
    return Path(dataset.root)


def _decode(png: bytes, size: int, crop: list[int] | None = None) -> np.ndarray:
    from PIL import Image

    from clipft.preprocess import crop_and_resize

    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    return crop_and_resize(image, crop or [], size).transpose(2, 0, 1)


def stored_image_crop(meta: DatasetMeta, source: str, image_size: int, crop: list[int] | None) -> list[int] | None:
    """The crop to give a dataset's stored images for a model of ``image_size`` that sees ``crop`` of
    the camera image: that crop, or none where the images are already this model's view
    (``clipft collect --view-size``: the model's size and exactly its crop, so that the export
    records the crop that eval and scoring apply to camera images); another model is refused."""
    if not meta.view_size:
        return crop
    if meta.view_size != image_size or list(crop or []) != list(meta.view_crop):
        raise ConfigError(
            f"dataset {source}: its images are already a model's view ({meta.describe_images()}); it trains "
            f"a {meta.view_size}-px model with image_crop {list(meta.view_crop)}, not a {image_size}-px one "
            f"with {list(crop or [])}"
        )
    return None


def _view_check(meta: DatasetMeta, source: str, crop: list[int] | None):
    """``points -> in view`` for a dataset's frames: its task's scene, camera and image size, the model's crop."""
    from clipft.sim.camera_view import points_in_view
    from clipft.tasks import TASKS

    task = TASKS.get(meta.task)
    if task is None or task.simulator != "rearrange":
        raise ConfigError(
            f"dataset {source}: data.out_of_view_label needs a rearrangement twin's dataset (chair- or "
            f"box-rearrangement), whose object can leave the view; this one is {meta.task}"
        )
    return lambda points: points_in_view(task, meta.camera, meta.image_size, np.asarray(points), crop)


def load_task_frames(
    sources: list[str],
    image_size: int,
    only_tasks: list[str] | None = None,
    frame_stride: int = 1,
    crop: list[int] | None = None,
    columns: tuple[str, ...] = (),
    kind: str | None = None,
    out_of_view_label: bool = False,
) -> list[TaskFrames]:
    """Load the frames of the given datasets, grouped by task, resized to ``image_size`` (first
    cropped to ``crop``, [left, top, right, bottom], when one is given: ``ModelConfig.image_crop``);
    a dataset of stored model views is taken as it is (``stored_image_crop``).

    ``frame_stride`` k keeps every k-th stored frame (all episodes stay: less memory, the same
    variety). Images are decoded straight into one preallocated array per task. ``columns``: further
    numeric columns to keep (``TaskFrames.columns``); ``kind``: accept only datasets whose
    ``DatasetMeta.source`` is this (``controller``: move datasets). ``out_of_view_label``: frames whose
    object centre lies outside the model's view of the camera image (``points_in_view``) all get the
    task's lowest y (option ``data.out_of_view_label``).
    """
    import pyarrow.parquet as parquet

    grouped: dict[str, dict] = {}
    for dataset_number, source in enumerate(sources):
        root = resolve_dataset_root(source)
        if not (root / CLIPFT_META).is_file():
            raise ConfigError(
                f"dataset {source}: no task texts ({CLIPFT_META} is missing); collect it with `clipft collect`"
            )
        meta = DatasetMeta.read(root)
        check_dataset(root)  # a damaged file is one line naming it and the repair, not a decoding traceback
        if not meta.t1 or not meta.t2:
            raise ConfigError(f"dataset {source}: its metadata has no T1/T2 texts")
        if kind is not None and meta.source != kind:
            raise ConfigError(
                f"dataset {source}: its frames are {meta.source} samples; {kind} samples are needed here"
                + (" (record them with `clipft collect-moves`)" if kind == "controller" else "")
            )
        if only_tasks and meta.task not in only_tasks:
            continue
        entry = grouped.setdefault(meta.task, {"t1": meta.t1, "t2": meta.t2, "files": []})
        if (entry["t1"], entry["t2"]) != (meta.t1, meta.t2):
            raise ConfigError(
                f"dataset {source}: task {meta.task} has texts {meta.t1!r}/{meta.t2!r}, another dataset has {entry['t1']!r}/{entry['t2']!r}"
            )
        dataset_crop = stored_image_crop(meta, source, image_size, crop)
        view = _view_check(meta, source, crop) if out_of_view_label else None
        for file in sorted((root / "data").glob("chunk-*/file-*.parquet")):
            rows = parquet.ParquetFile(file).metadata.num_rows
            entry["files"].append((dataset_number, file, rows, dataset_crop, view))
    if only_tasks:
        missing = sorted(set(only_tasks) - set(grouped))
        if missing:
            raise ConfigError(
                f"data.tasks names {', '.join(missing)}, but no given dataset holds it (found: {', '.join(grouped) or 'none'})"
            )
    tasks = []
    for name, entry in grouped.items():
        total = sum(len(range(0, rows, frame_stride)) for _, _, rows, _, _ in entry["files"])
        if total < 2:
            raise ConfigError(f"task {name}: {total} frame(s) in the datasets; at least two are needed to form a pair")
        images = np.empty((total, 3, image_size, image_size), dtype=np.uint8)
        y, episodes, outside, filled = [], [], [], 0
        extra: dict[str, list] = {column: [] for column in columns}
        for dataset_number, file, _rows, dataset_crop, view in entry["files"]:
            read = [IMAGE_KEY, "y", "episode_index", *columns, *(["object_position"] if view else [])]
            table = parquet.read_table(file, columns=list(dict.fromkeys(read)))
            keep = range(0, table.num_rows, frame_stride)
            cells = table.column(IMAGE_KEY).to_pylist()
            for row in keep:
                images[filled] = _decode(cells[row]["bytes"], image_size, dataset_crop)
                filled += 1
            values = table.column("y").to_pylist()
            y += [float(np.asarray(values[row]).reshape(-1)[0]) for row in keep]
            indices = table.column("episode_index").to_pylist()
            episodes += [dataset_number * 1_000_000 + int(indices[row]) for row in keep]
            if view:
                positions = table.column("object_position").to_pylist()
                outside += (~view([positions[row] for row in keep])).tolist()
            else:
                outside += [False] * len(keep)
            for column in columns:
                values = table.column(column).to_pylist()
                extra[column] += [np.asarray(values[row], dtype=np.float64).reshape(-1) for row in keep]
            del table, cells
        labels = torch.tensor(y, dtype=torch.float64)
        labels[torch.tensor(outside, dtype=torch.bool)] = labels.min()
        tasks.append(
            TaskFrames(
                name=name,
                t1=entry["t1"],
                t2=entry["t2"],
                images=torch.from_numpy(images),
                y=labels,
                episodes=torch.tensor(episodes, dtype=torch.int64),
                columns={column: torch.from_numpy(np.stack(values)) for column, values in extra.items()},
            )
        )
    if not tasks:
        raise ConfigError(f"no frames found in {', '.join(sources)}")
    return tasks


def split_by_episode(
    task: TaskFrames, validation_fraction: float, generator: torch.Generator
) -> tuple[TaskFrames, TaskFrames | None]:
    """Hold out whole episodes (neighbouring frames of one episode are near-duplicates)."""
    episodes = torch.unique(task.episodes)
    if validation_fraction == 0:
        return task, None
    if len(episodes) < 2:
        raise ConfigError(
            f"task {task.name}: one episode only, so no episode can be held out; collect more samples or set data.validation_fraction=0"
        )
    order = episodes[torch.randperm(len(episodes), generator=generator)]
    held_out = order[: max(1, round(validation_fraction * len(episodes)))]
    mask = torch.isin(task.episodes, held_out)
    return task.subset(~mask), task.subset(mask)


def sample_pairs(
    tasks: list[TaskFrames],
    count: int,
    generator: torch.Generator,
    margin: float = 0.0,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Draw ``count`` pairs: (task index, first frame index, second frame index) tensors.

    Tasks are drawn uniformly (the paper loops over tasks), then two distinct frames of that
    task; pairs with |y2 - y1| < margin are redrawn.
    """
    task_index = torch.randint(len(tasks), (count,), generator=generator)
    first = torch.empty(count, dtype=torch.int64)
    second = torch.empty(count, dtype=torch.int64)
    for number, task in enumerate(tasks):
        pending = (task_index == number).nonzero().flatten()
        size = len(task)
        for _attempt in range(100):
            if len(pending) == 0:
                break
            a = torch.randint(size, (len(pending),), generator=generator)
            b = (a + 1 + torch.randint(size - 1, (len(pending),), generator=generator)) % size  # b != a
            keep = torch.ones(len(pending), dtype=torch.bool)
            first[pending], second[pending] = a, b
            if margin > 0:
                keep &= (task.y[b] - task.y[a]).abs() >= margin
            pending = pending[~keep]
        if len(pending):
            raise ConfigError(
                f"task {task.name}: could not draw pairs with |y2 - y1| >= data.pair_margin={margin}; lower it"
            )
    return task_index, first, second


def sample_groups(
    tasks: list[TaskFrames],
    groups: int,
    size: int,
    generator: torch.Generator,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Draw ``groups`` groups of ``size`` distinct frames of one task (option ``data.group_size``).

    Returns (task index (G,), frame indices (G, size)). A group's task is drawn like a pair's
    (uniformly); its frames uniformly from any episodes of that task.
    """
    task_index = torch.randint(len(tasks), (groups,), generator=generator)
    frames = torch.empty((groups, size), dtype=torch.int64)
    for row, number in enumerate(task_index.tolist()):
        task = tasks[number]
        if len(task) < size:
            raise ConfigError(f"task {task.name}: {len(task)} training frames, fewer than data.group_size={size}")
        frames[row] = torch.randperm(len(task), generator=generator)[:size]
    return task_index, frames
