"""Where frames to score come from: a LeRobot dataset (any image key), a video file, a folder of frames.

Each source yields episodes of consecutive frames as (N, H, W, 3) uint8 arrays, with the
dataset's y = -distance where it has one, and says which texts it carries (a clipft dataset's
``meta/clipft.json``). Problems are a :class:`SourceError` whose message names the source and
says what would be accepted.
"""

from __future__ import annotations

import io
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".gif", ".m4v")
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".webp")


class SourceError(ValueError):
    """A source of frames that cannot be read; the message says what was wrong and what is accepted."""


@dataclass
class Episode:
    """Consecutive frames of one episode."""

    index: int
    frames: np.ndarray
    """(N, H, W, 3) uint8."""
    frame_indices: np.ndarray
    """(N,) the frames' indices within the episode (the dataset's frame_index)."""
    y: np.ndarray | None
    """(N,) the dataset's y = -distance to the goal, or None where the source has none."""


class DatasetSource:
    """A LeRobot v3.0 dataset folder: an image key stored as images (PNG/JPEG in the parquet files) or as
    video (LeRobot's mp4 files, each episode a time range of one file, decoded here with PyAV)."""

    kind = "dataset"

    def __init__(self, root: Path, image_key: str = "") -> None:
        self.root = root
        info = json.loads((root / "meta" / "info.json").read_text())
        features = info.get("features", {})
        images = [key for key, feature in features.items() if feature.get("dtype") in ("image", "video")]
        if not images:
            raise SourceError(
                f"dataset {root}: no image or video feature in meta/info.json (features: {', '.join(features)})"
            )
        if not image_key:
            if len(images) > 1:
                raise SourceError(
                    f"dataset {root} has several image keys; choose one with --image-key ({', '.join(images)})"
                )
            image_key = images[0]
        if image_key not in images:
            raise SourceError(f"dataset {root}: unknown image key {image_key!r}; its image keys: {', '.join(images)}")
        self.image_key = image_key
        self.video = features[image_key]["dtype"] == "video"
        self.fps = float(info.get("fps") or 0)
        self.video_path = info.get("video_path")
        if self.video and (not self.video_path or self.fps <= 0):
            raise SourceError(
                f"dataset {root}: {image_key!r} is a video key, but meta/info.json has no video_path or fps"
            )
        self.has_y = "y" in features
        self.files = sorted((root / "data").glob("chunk-*/file-*.parquet"))
        if not self.files:
            raise SourceError(f"dataset {root}: no data/chunk-*/file-*.parquet files")
        self.description = f"LeRobot dataset {root} ({image_key})"

    def texts(self) -> tuple[str, str] | None:
        """T1/T2 from a clipft dataset's meta/clipft.json, or None."""
        from clipft.collect.dataset import CLIPFT_META

        path = self.root / CLIPFT_META
        if not path.is_file():
            return None
        meta = json.loads(path.read_text())
        return (meta["t1"], meta["t2"]) if meta.get("t1") and meta.get("t2") else None

    def episodes(self, limit: int = 0) -> Iterator[Episode]:
        """The dataset's episodes in order of episode_index (frames ordered by frame_index)."""
        import pyarrow.parquet as parquet

        columns = (
            ["episode_index", "frame_index"] + (["y"] if self.has_y else []) + (["timestamp"] if self.video else [])
        )
        table = {column: [] for column in columns}
        for file in self.files:
            part = parquet.read_table(file, columns=columns)
            for column in columns:
                table[column] += part.column(column).to_pylist()
        episode_of = np.asarray(table["episode_index"], dtype=np.int64)
        order = np.lexsort((np.asarray(table["frame_index"]), episode_of))
        wanted = list(dict.fromkeys(episode_of[order].tolist()))
        if limit:
            wanted = wanted[:limit]
        cells = []
        for file in [] if self.video else self.files:  # the wanted episodes' images, decoded one episode at a time
            part = parquet.read_table(file, columns=[self.image_key, "episode_index"])
            keep = np.isin(np.asarray(part.column("episode_index").to_pylist()), wanted)
            cells += [
                cell if chosen else None
                for cell, chosen in zip(part.column(self.image_key).to_pylist(), keep, strict=True)
            ]
        videos = self._episode_videos() if self.video else {}
        for episode in wanted:
            rows = order[episode_of[order] == episode]
            if self.video:
                timestamps = [float(table["timestamp"][row]) for row in rows]
                frames = self._video_frames(*videos[episode], timestamps)
            else:
                frames = np.stack([_decode_cell(cells[row], self.root, self.image_key) for row in rows])
            y = None
            if self.has_y:
                y = np.asarray([float(np.asarray(table["y"][row]).reshape(-1)[0]) for row in rows])
            yield Episode(episode, frames, np.asarray(table["frame_index"])[rows], y)

    def _episode_videos(self) -> dict[int, tuple[Path, float]]:
        """episode_index -> (its video file, the time in that file where the episode starts), from meta/episodes."""
        import pyarrow.parquet as parquet

        prefix = f"videos/{self.image_key}/"
        columns = ["episode_index", prefix + "chunk_index", prefix + "file_index", prefix + "from_timestamp"]
        result = {}
        for file in sorted((self.root / "meta" / "episodes").glob("chunk-*/file-*.parquet")):
            for row in parquet.read_table(file, columns=columns).to_pylist():
                path = self.video_path.format(
                    video_key=self.image_key, chunk_index=row[columns[1]], file_index=row[columns[2]]
                )
                result[row["episode_index"]] = (self.root / path, float(row[columns[3]]))
        return result

    def _video_frames(self, path: Path, start: float, timestamps: list[float]) -> np.ndarray:
        """The frames at ``start + timestamp`` of a LeRobot video file (nearest frame within half a frame)."""
        import av

        wanted = [start + timestamp for timestamp in timestamps]
        tolerance = 0.5 / self.fps
        found: dict[int, np.ndarray] = {}
        try:
            with av.open(str(path)) as container:
                stream = container.streams.video[0]
                container.seek(int(max(wanted[0] - tolerance, 0) / stream.time_base), stream=stream, backward=True)
                for frame in container.decode(stream):
                    if frame.time is None or frame.time < wanted[0] - tolerance:
                        continue
                    if frame.time > wanted[-1] + tolerance:
                        break
                    found[round((frame.time - start) * self.fps)] = frame.to_ndarray(format="rgb24")
        except (av.FFmpegError, IndexError) as error:
            raise SourceError(f"dataset {self.root}: video {path} cannot be decoded ({error})") from error
        keys = [round(timestamp * self.fps) for timestamp in timestamps]
        missing = [timestamp for timestamp, key in zip(timestamps, keys, strict=True) if key not in found]
        if missing:
            raise SourceError(
                f"dataset {self.root}: video {path} has no frame at {len(missing)} of the episode's timestamps "
                f"(first: {start + missing[0]:.3f} s)"
            )
        return np.stack([found[key] for key in keys])


def _decode_cell(cell, root: Path, key: str) -> np.ndarray:
    from PIL import Image

    if cell.get("bytes"):
        data = io.BytesIO(cell["bytes"])
    elif cell.get("path"):
        data = root / cell["path"]
    else:
        raise SourceError(f"dataset {root}: a {key} cell holds neither image bytes nor a path")
    return np.asarray(Image.open(data).convert("RGB"))


class VideoSource:
    """A video file, decoded with PyAV: one episode of all its frames."""

    kind = "video"

    def __init__(self, path: Path) -> None:
        self.path = path
        self.description = f"video {path}"

    def texts(self) -> None:
        return None

    def episodes(self, limit: int = 0) -> Iterator[Episode]:
        import av

        try:
            with av.open(str(self.path)) as container:
                if not container.streams.video:
                    raise SourceError(f"video {self.path}: the file has no video stream")
                frames = [frame.to_ndarray(format="rgb24") for frame in container.decode(video=0)]
        except av.FFmpegError as error:
            raise SourceError(
                f"video {self.path} cannot be decoded ({error}); give a video PyAV/FFmpeg reads (mp4, avi, mkv, ...)"
            ) from error
        if len(frames) < 2:
            raise SourceError(f"video {self.path}: {len(frames)} decodable frame(s); at least two are needed")
        yield Episode(0, np.stack(frames), np.arange(len(frames)), None)


class FolderSource:
    """A folder of image files (png, jpg, ...), in sorted file-name order: one episode."""

    kind = "folder"

    def __init__(self, path: Path) -> None:
        self.path = path
        self.files = sorted(file for file in path.iterdir() if file.suffix.lower() in IMAGE_SUFFIXES)
        if len(self.files) < 2:
            raise SourceError(
                f"folder {path}: {len(self.files)} image file(s) ({', '.join(IMAGE_SUFFIXES)}); at least two frames "
                "are needed (or give a LeRobot dataset folder, which has meta/info.json)"
            )
        self.description = f"folder {path} ({len(self.files)} frames)"

    def texts(self) -> None:
        return None

    def episodes(self, limit: int = 0) -> Iterator[Episode]:
        from PIL import Image, UnidentifiedImageError

        frames = []
        for file in self.files:
            try:
                frames.append(np.asarray(Image.open(file).convert("RGB")))
            except (UnidentifiedImageError, OSError) as error:
                raise SourceError(f"folder {self.path}: {file.name} is not a readable image ({error})") from error
        shapes = sorted({frame.shape for frame in frames})
        if len(shapes) > 1:
            raise SourceError(f"folder {self.path}: frames of different sizes {shapes}; all frames must be one size")
        yield Episode(0, np.stack(frames), np.arange(len(frames)), None)


def open_source(source: str, image_key: str = "") -> DatasetSource | VideoSource | FolderSource:
    """A dataset folder (meta/info.json), a Hub dataset id ORG/NAME, a video file or a folder of frames."""
    path = Path(source)
    if path.is_dir():
        if (path / "meta" / "info.json").is_file():
            return DatasetSource(path, image_key)
        if image_key:
            raise SourceError(f"--image-key {image_key!r} is for LeRobot datasets; {source} is a folder of frames")
        return FolderSource(path)
    if path.is_file():
        if image_key:
            raise SourceError(f"--image-key {image_key!r} is for LeRobot datasets; {source} is a file")
        return VideoSource(path)
    if source.count("/") == 1 and not source.startswith((".", "/")) and not path.suffix:
        from clipft.train.data import resolve_dataset_root

        return DatasetSource(resolve_dataset_root(source), image_key)
    raise SourceError(
        f"source {source!r} does not exist; give a LeRobot dataset folder or Hub id ORG/NAME, a video file "
        f"({', '.join(VIDEO_SUFFIXES)}) or a folder of frames ({', '.join(IMAGE_SUFFIXES)})"
    )
