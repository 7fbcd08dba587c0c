"""CPU ms per frame of clipft's crop + resize (torch, antialiased bicubic) against PIL's bicubic.

Ten 224-px frames cropped to [56, 28, 224, 196] and resized to 112 px, the six-task recipe's view,
alternating the two filters; prints the medians and how far the two results differ.

    OMP_NUM_THREADS=1 python scripts/bench_resize.py [--frames PNG_FOLDER]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from PIL import Image

from clipft.preprocess import preprocess_images

CROP = [56, 28, 224, 196]


def pil_resize(images: np.ndarray, size: int) -> np.ndarray:
    left, top, right, bottom = CROP
    return np.stack(
        [np.asarray(Image.fromarray(im[top:bottom, left:right]).resize((size, size), Image.BICUBIC)) for im in images]
    )


def cpu_ms_per_frame(resize, images: np.ndarray, calls: int = 20) -> float:
    start = time.process_time()
    for _ in range(calls):
        resize(images)
    return (time.process_time() - start) / (calls * len(images)) * 1000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=Path, help="a folder of 224-px PNG frames (default: random pixels)")
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.frames:
        paths = sorted(args.frames.glob("*.png"))[:10]
        images = np.stack([np.asarray(Image.open(path).convert("RGB")) for path in paths])
    else:
        images = np.random.default_rng(0).integers(0, 256, (10, 224, 224, 3), dtype=np.uint8)
    filters = {
        "PIL bicubic": lambda frames: pil_resize(frames, 112),
        "torch antialiased bicubic": lambda frames: preprocess_images(frames, 112, CROP),
    }
    times = {name: [] for name in filters}
    for _ in range(args.repeats):
        for name, resize in filters.items():
            times[name].append(cpu_ms_per_frame(resize, images))
    for name, values in times.items():
        print(f"{name}: {np.median(values):.3f} CPU ms a frame (median of {args.repeats})")
    reference = pil_resize(images, 112).astype(int)
    ours = preprocess_images(images, 112, CROP).permute(0, 2, 3, 1).numpy().astype(int)
    print(
        f"largest difference {np.abs(reference - ours).max()} grey levels, {(reference != ours).mean():.2%} of values"
    )


if __name__ == "__main__":
    main()
