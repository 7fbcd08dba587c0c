"""Check a clipft dataset file by file, and repair it by keeping its longest intact run of episodes.

clipft writes every episode into data and episode-metadata parquet files of its own and closes
them before the next episode starts (:func:`seal_episode`), so a process killed at any moment
(kill -9, out of memory, power cut) damages at most the episode being saved: a data file without
its footer, an episode missing from the metadata, totals in ``meta/info.json`` one episode off,
PNGs left under ``images/``. :func:`inspect_dataset` finds all of that (and damage a kill cannot
cause: a truncated file or an image missing in an earlier episode, metadata that disagrees with
the data); :func:`repair_dataset` keeps episodes 0..k-1, the longest prefix whose data and
metadata agree, and rebuilds LeRobot's metadata (info, stats, tasks) from them. Keeping a prefix
keeps rollouts reproducible: ``clipft collect --resume`` re-runs the dropped rollouts from their
seeds, so a repaired and completed dataset holds the same samples as an uninterrupted run.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from clipft.collect.dataset import (
    CLIPFT_META,
    FPS,
    IMAGE_KEY,
    ROBOT_TYPE,
    DatasetMeta,
    dataset_features,
    sort_stats,
)

DATA_GLOB = "data/chunk-*/file-*.parquet"
EPISODES_GLOB = "meta/episodes/chunk-*/file-*.parquet"
IMAGES = "images"
"""LeRobot's folder of PNGs of the episode being recorded (empty between episodes)."""


class DatasetDamaged(ValueError):
    """A dataset whose files disagree or cannot be read; the message names the file and the repair."""


SEALING_FILE_SIZE_MB = 1e-6
"""The data-file size limit in memory while clipft records: below any file's size, so LeRobot's own
rolling-file rule starts new data and episode-metadata files for every episode."""
LEGACY_FILE_SIZE = (
    "meta/info.json has data_files_size_in_mb 0, as clipft wrote it with lerobot 0.4.4 (lerobot 0.6 refuses 0)"
)


def seal_episode(dataset) -> None:
    """Make the episode just saved durable: close LeRobot's data and episode-metadata parquet
    writers (footers written, metadata buffer flushed).

    LeRobot keeps both writers open across episodes. With the size limit of
    ``SEALING_FILE_SIZE_MB`` in memory, its rolling-file rule puts the next episode into new files,
    so each episode lives in files that are complete once written; ``meta/info.json`` is then
    rewritten (atomically) with LeRobot's default limit, which loads anywhere.
    """
    import dataclasses

    from lerobot.datasets.utils import DEFAULT_DATA_FILE_SIZE_IN_MB

    dataset.writer.close_writer()
    dataset.meta._close_writer()  # LeRobot's own flush of the episode-metadata buffer and footer
    root = Path(dataset.root)
    info = dataclasses.replace(dataset.meta.info, data_files_size_in_mb=DEFAULT_DATA_FILE_SIZE_IN_MB)
    _write_atomically(
        root / "meta" / "info.json",
        lambda temporary: temporary.write_text(json.dumps(info.to_dict(), indent=4, ensure_ascii=False)),
    )
    dataset.meta.info.data_files_size_in_mb = SEALING_FILE_SIZE_MB
    sort_stats(root)  # LeRobot rewrote it, in set order, when it saved the episode


def _relative(root: Path, path: Path) -> str:
    return str(path.relative_to(root))


@dataclass
class Inspection:
    """What :func:`inspect_dataset` found: the intact prefix and every problem past it."""

    root: Path
    kept_episodes: int
    kept_frames: int
    problems: list[str] = field(default_factory=list)
    damaged_files: list[str] = field(default_factory=list)
    """Files that cannot be read (relative to ``root``)."""
    tail_only: bool = True
    """Every problem is of the kind a killed writer leaves: only the last episode is affected."""
    stored_episodes: int = 0
    """Episodes present in the metadata or the data, intact or not."""

    @property
    def ok(self) -> bool:
        return not self.problems

    def message(self) -> str:
        """One line: what is wrong, the first damaged file, and the repair command."""
        first = self.problems[0] + (f" (and {len(self.problems) - 1} more problems)" if len(self.problems) > 1 else "")
        keeps = f"keeps its first {self.kept_episodes} episodes, {self.kept_frames} samples"
        return f"dataset {self.root} is damaged: {first}; repair it with `clipft repair {self.root}` ({keeps})"


def _unreadable(name: str, error: Exception) -> str:
    text = str(error)
    reason = "no parquet footer: cut short" if "magic bytes" in text or "footer" in text else text.splitlines()[0][:80]
    return f"{name} is truncated or unreadable ({reason})"


def _read_table(path: Path, columns: list[str] | None = None):
    import pyarrow.parquet as parquet

    return parquet.read_table(path, columns=columns)


def inspect_dataset(root: Path, images: bool = True) -> Inspection:
    """Check every file of the dataset at ``root`` (``images``: also that every row holds PNG bytes)."""
    import pyarrow.compute as compute

    root = Path(root)
    inspection = Inspection(root, 0, 0)
    problems = inspection.problems
    info = None
    try:
        info = json.loads((root / "meta" / "info.json").read_text())
    except (OSError, ValueError) as error:
        problems.append(f"meta/info.json cannot be read ({type(error).__name__})")
        inspection.damaged_files.append("meta/info.json")

    if info is not None and not info.get("data_files_size_in_mb", 1) > 0:
        problems.append(LEGACY_FILE_SIZE)

    # data files: which rows of which episode each intact file holds
    rows_of: dict[int, list[tuple[str, int, int, int]]] = {}  # episode -> (file, count, first index, last index)
    damaged_data: set[str] = set()
    for path in sorted(root.glob(DATA_GLOB)):
        name = _relative(root, path)
        try:
            columns = ["episode_index", "index"] + ([IMAGE_KEY] if images else [])
            table = _read_table(path, columns)
        except Exception as error:  # pyarrow raises ArrowInvalid/OSError for a cut file
            problems.append(_unreadable(name, error))
            inspection.damaged_files.append(name)
            damaged_data.add(name)
            continue
        episode = np.asarray(table.column("episode_index").to_numpy())
        index = np.asarray(table.column("index").to_numpy())
        missing = np.zeros(len(episode), dtype=bool)
        if images:
            png = table.column(IMAGE_KEY).combine_chunks().field("bytes")
            lengths = compute.fill_null(compute.binary_length(png), 0).to_numpy(zero_copy_only=False)
            missing = np.asarray(lengths) == 0
        for value in np.unique(episode):
            mask = episode == value
            rows_of.setdefault(int(value), []).append(
                (name, int(mask.sum()), int(index[mask].min()), int(index[mask].max()))
            )
            if missing[mask].any():
                problems.append(f"{name}: episode {int(value)} has {int(missing[mask].sum())} rows without an image")
                inspection.damaged_files.append(name)
                damaged_data.add(f"{name}#{int(value)}")

    # episode metadata
    episodes: dict[int, dict] = {}
    for path in sorted(root.glob(EPISODES_GLOB)):
        name = _relative(root, path)
        try:
            frame = _read_table(
                path,
                [
                    "episode_index",
                    "length",
                    "dataset_from_index",
                    "dataset_to_index",
                    "data/chunk_index",
                    "data/file_index",
                ],
            ).to_pylist()
        except Exception as error:
            problems.append(_unreadable(name, error))
            inspection.damaged_files.append(name)
            continue
        for row in frame:
            episodes[int(row["episode_index"])] = {**row, "file": name}

    # the intact prefix: metadata, data file and rows agree, episode by episode
    kept, frames = 0, 0
    while kept in episodes:
        row = episodes[kept]
        data_name = f"data/chunk-{row['data/chunk_index']:03d}/file-{row['data/file_index']:03d}.parquet"
        parts = rows_of.get(kept, [])
        intact = (
            len(parts) == 1
            and parts[0][0] == data_name
            and f"{data_name}#{kept}" not in damaged_data
            and parts[0][1] == row["length"]
            and (parts[0][2], parts[0][3] + 1) == (row["dataset_from_index"], row["dataset_to_index"])
            and row["dataset_from_index"] == frames
        )
        if not intact:
            problems.append(
                f"episode {kept}: {row['file']} lists {row['length']} rows in {data_name}, the data holds "
                f"{sum(part[1] for part in parts)}"
            )
            break
        kept += 1
        frames += row["length"]
    inspection.kept_episodes, inspection.kept_frames = kept, frames

    if kept == 0:
        problems.append("it holds no saved episode (a collection stopped before its first rollout was saved)")
    beyond_meta = sorted(episode for episode in episodes if episode >= kept)
    beyond_data = sorted(episode for episode in rows_of if episode >= kept)
    if beyond_data and not beyond_meta:
        problems.append(f"the data holds episode(s) {beyond_data} that meta/episodes does not list")
    if info is not None and (info.get("total_episodes"), info.get("total_frames")) != (kept, frames):
        problems.append(
            f"meta/info.json says {info.get('total_episodes')} episodes and {info.get('total_frames')} samples, "
            f"the intact data holds {kept} and {frames}"
        )
    try:
        json.loads((root / "meta" / "stats.json").read_text())
    except (OSError, ValueError) as error:
        if kept or (root / "meta" / "stats.json").exists():
            problems.append(f"meta/stats.json cannot be read ({type(error).__name__})")
            inspection.damaged_files.append("meta/stats.json")
    if (root / "meta" / "tasks.parquet").exists() or kept:
        try:
            _read_table(root / "meta" / "tasks.parquet")
        except Exception as error:
            problems.append(f"meta/tasks.parquet is truncated or unreadable ({type(error).__name__})")
            inspection.damaged_files.append("meta/tasks.parquet")
    if (root / IMAGES).exists() and any((root / IMAGES).rglob("*.png")):
        problems.append(f"{IMAGES}/ holds PNGs of an episode that was never saved")

    dropped = set(beyond_meta) | set(beyond_data)
    inspection.stored_episodes = kept + len(dropped)
    # what a killed writer leaves: damage to the last episode only, in the newest files
    newest = _last_files(root)
    inspection.tail_only = len(dropped) <= 1 and all(
        name in newest for name in inspection.damaged_files if name.startswith(("data/", "meta/episodes/"))
    )
    return inspection


def _last_files(root: Path) -> set[str]:
    """The newest data and episode-metadata files (the only ones a killed writer can leave open)."""
    last = set()
    for pattern in (DATA_GLOB, EPISODES_GLOB):
        files = sorted(root.glob(pattern))
        if files:
            last.add(_relative(root, files[-1]))
    return last


def check_dataset(root: Path, images: bool = True) -> None:
    """Raise :class:`DatasetDamaged` (one line: the problem, the file, the repair) unless ``root`` is intact."""
    inspection = inspect_dataset(root, images)
    if not inspection.ok:
        raise DatasetDamaged(inspection.message())


@dataclass(frozen=True)
class Repair:
    kept_episodes: int
    kept_frames: int
    dropped_episodes: int
    removed: list[str]
    """Files removed or rewritten (relative to the dataset root)."""


def _write_atomically(path: Path, write) -> None:
    temporary = path.with_name(path.name + ".tmp")
    write(temporary)
    with open(temporary, "rb") as stream:
        os.fsync(stream.fileno())
    os.replace(temporary, path)


def repair_dataset(root: Path) -> Repair:
    """Keep episodes 0..k-1 (the intact prefix of :func:`inspect_dataset`) and rebuild the metadata.

    Files holding only later episodes are removed, files mixing kept and later episodes are
    rewritten with the kept rows, PNGs of an unsaved episode are removed, and ``meta/info.json``,
    ``meta/stats.json`` and ``meta/tasks.parquet`` are rebuilt from the kept episodes with
    LeRobot's own writers. Each step is idempotent: a repair that is itself killed is repeated.
    """
    import pandas as pd
    import pyarrow.parquet as parquet
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.dataset_metadata import CODEBASE_VERSION
    from lerobot.datasets.feature_utils import create_empty_dataset_info
    from lerobot.datasets.io_utils import write_stats
    from lerobot.datasets.utils import DEFAULT_DATA_FILE_SIZE_IN_MB
    from lerobot.utils.constants import DEFAULT_FEATURES
    from lerobot.utils.utils import unflatten_dict

    root = Path(root)
    inspection = inspect_dataset(root)
    kept = inspection.kept_episodes
    removed: list[str] = []
    if inspection.ok:
        return Repair(kept, inspection.kept_frames, 0, removed)

    def keep_rows(path: Path, column: str) -> None:
        name = _relative(root, path)
        try:
            table = parquet.read_table(path)
        except Exception:
            path.unlink()
            removed.append(name)
            return
        episodes = table.column(column).to_numpy()
        if (episodes < kept).all():
            return
        removed.append(name)
        if not (episodes < kept).any():
            path.unlink()
            return
        filtered = table.filter(episodes < kept)
        _write_atomically(path, lambda temporary: parquet.write_table(filtered, temporary, compression="snappy"))

    for path in sorted(root.glob(DATA_GLOB)):
        keep_rows(path, "episode_index")
    for path in sorted(root.glob(EPISODES_GLOB)):
        keep_rows(path, "episode_index")
    if (root / IMAGES).exists():
        shutil.rmtree(root / IMAGES)
        removed.append(f"{IMAGES}/")

    rows = []
    for path in sorted(root.glob(EPISODES_GLOB)):
        rows.extend(parquet.read_table(path).to_pylist())
    rows.sort(key=lambda row: row["episode_index"])

    meta = DatasetMeta.read(root) if (root / CLIPFT_META).is_file() else None
    try:
        info = json.loads((root / "meta" / "info.json").read_text())
    except (OSError, ValueError) as error:
        if meta is None:
            raise DatasetDamaged(
                f"dataset {root}: meta/info.json and {CLIPFT_META} are both unreadable; collect it again"
            ) from error
        info = create_empty_dataset_info(
            CODEBASE_VERSION,
            FPS,
            {**dataset_features(meta.stored_size()), **DEFAULT_FEATURES},
            use_videos=False,
            robot_type=ROBOT_TYPE,
        ).to_dict()
        removed.append("meta/info.json")
    if not info.get("data_files_size_in_mb", 1) > 0:  # clipft with lerobot 0.4.4 wrote 0
        info["data_files_size_in_mb"] = DEFAULT_DATA_FILE_SIZE_IN_MB
        removed.append("meta/info.json")
    info["total_episodes"] = kept
    info["total_frames"] = int(sum(row["length"] for row in rows))
    info["splits"] = {"train": f"0:{kept}"}

    tasks: list[str] = []
    for row in rows:
        tasks.extend(task for task in row["tasks"] if task not in tasks)
    try:
        table = pd.read_parquet(root / "meta" / "tasks.parquet")
        if not set(tasks) <= set(table.index):
            raise ValueError("tasks missing")
    except Exception:
        table = pd.DataFrame({"task_index": range(len(tasks))}, index=pd.Index(tasks, name="task"))
        _write_atomically(root / "meta" / "tasks.parquet", lambda temporary: table.to_parquet(temporary))
        removed.append("meta/tasks.parquet")
    info["total_tasks"] = len(table)

    if rows:
        episode_stats = []
        for row in rows:
            flat = {
                key.removeprefix("stats/"): np.asarray(value) for key, value in row.items() if key.startswith("stats/")
            }
            episode_stats.append(
                {key: {k: np.asarray(v) for k, v in value.items()} for key, value in unflatten_dict(flat).items()}
            )
        stats = aggregate_stats(episode_stats)
        stats_path = root / "meta" / "stats.json"
        temporary_root = root / "meta" / ".stats"
        temporary_root.mkdir(exist_ok=True)
        write_stats(stats, temporary_root)
        sort_stats(temporary_root)
        os.replace(temporary_root / "meta" / "stats.json", stats_path)
        shutil.rmtree(temporary_root)
    info_path = root / "meta" / "info.json"
    _write_atomically(info_path, lambda temporary: temporary.write_text(json.dumps(info, indent=4) + "\n"))
    return Repair(kept, info["total_frames"], inspection.stored_episodes - kept, removed)
