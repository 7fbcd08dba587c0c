"""How clipft writes LeRobot episodes: PNGs encoded in a thread, image statistics from a few frames,
image bytes embedded one episode at a time.

All keep LeRobot's own formats and computations and only change their cost; sealing each
episode for durability is :func:`clipft.collect.integrity.seal_episode`.
"""

from __future__ import annotations

from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

import numpy as np


class PngWriter:
    """Threaded PNG writer with LeRobot's image-writer interface, at zlib level 1.

    LeRobot writes dataset images synchronously at level 6 (~11 ms per 224x224 frame here);
    level 1 is ~4 ms for ~8% more bytes, still lossless, and the encoding overlaps rendering.
    """

    def __init__(self) -> None:
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="clipft-png")
        self._pending: list[Future] = []

    def save_image(self, image, fpath: Path, compress_level: int = 1) -> None:
        from lerobot.datasets.image_writer import write_image

        self._pending.append(self._pool.submit(write_image, image, fpath, 1))

    def wait_until_done(self) -> None:
        pending, self._pending = self._pending, []
        for future in pending:
            future.result()

    def stop(self) -> None:
        self.wait_until_done()
        self._pool.shutdown()


@contextmanager
def sampled_image_statistics(frames_per_episode: int) -> Iterator[None]:
    """Compute LeRobot's per-episode image statistics from ``frames_per_episode`` evenly spaced frames.

    LeRobot decodes up to 100 frames of every episode for per-channel image statistics (mean,
    std, quantiles), a large share of collection time on a small CPU. The statistics stay LeRobot's own computation, only on fewer
    frames, as LeRobot itself already subsamples long episodes. Non-image features are untouched.
    """
    import lerobot.datasets.dataset_writer as dataset_writer

    original = dataset_writer.compute_episode_stats

    def compute_episode_stats(episode_data: dict, features: dict, *args, **kwargs):
        thinned = dict(episode_data)
        for key, feature in features.items():
            paths = thinned.get(key)
            if feature["dtype"] in ("image", "video") and isinstance(paths, list) and len(paths) > frames_per_episode:
                indices = np.linspace(0, len(paths) - 1, frames_per_episode).round().astype(int)
                thinned[key] = [paths[index] for index in indices]
        return original(thinned, features, *args, **kwargs)

    dataset_writer.compute_episode_stats = compute_episode_stats
    try:
        yield
    finally:
        dataset_writer.compute_episode_stats = original


@contextmanager
def batched_image_embedding() -> Iterator[None]:
    """Embed an episode's PNG bytes into its table in one call of ``datasets``' ``embed_table_storage``.

    LeRobot's ``embed_images`` maps that same function over the episode one frame at a time, and
    ``datasets`` rebuilds the table's schema for every frame: most of the cost of saving an episode.
    Applied to the whole table at once it gives the same table (tested).
    """
    import lerobot.datasets.dataset_writer as dataset_writer

    original = dataset_writer.embed_images

    def embed_images(dataset):
        from datasets.table import embed_table_storage

        original_format = dataset.format
        embedded = dataset.with_format("arrow").map(embed_table_storage, batched=True, batch_size=None)
        return embedded.with_format(**original_format)

    dataset_writer.embed_images = embed_images
    try:
        yield
    finally:
        dataset_writer.embed_images = original


@contextmanager
def episode_saving(frames_per_episode: int) -> Iterator[None]:
    """Both of this module's savings for the episodes saved inside: image statistics from
    ``frames_per_episode`` frames and batched image embedding."""
    with sampled_image_statistics(frames_per_episode), batched_image_embedding():
        yield
