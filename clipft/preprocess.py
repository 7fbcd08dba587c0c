"""The one preprocessing of camera images, shared by training, the scorers and text accuracy.

A camera image is cropped to the model's ``image_crop`` (if any), resized to the model's input
size with torch's antialiased bicubic filter on uint8 (PIL's filter to within 2 grey levels, and
faster: docs/benchmarks.md), kept as uint8 (3, S, S), and normalised with the model's image mean
and std (open_clip's ToTensor + Normalize) just before the forward. Training frames and closed-loop
camera images go through exactly these functions, so a scorer sees what the model was trained on.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from clipft.errors import ModelError

if TYPE_CHECKING:  # torch and numpy load with the first image, not with the config classes
    import numpy as np
    import torch


def check_crop(crop, image_shape: tuple[int, int] | None = None) -> None:
    """A crop is [left, top, right, bottom] with left < right and top < bottom, inside (height, width)."""
    if len(crop) != 4 or not (0 <= crop[0] < crop[2] and 0 <= crop[1] < crop[3]):
        raise ModelError(
            f"model.image_crop {list(crop)} must be [left, top, right, bottom] pixels with left < right and "
            "top < bottom (e.g. [56, 28, 224, 196]), or [] for the whole image"
        )
    if image_shape is not None and (crop[2] > image_shape[1] or crop[3] > image_shape[0]):
        raise ModelError(
            f"model.image_crop {list(crop)} reaches outside the {image_shape[1]}x{image_shape[0]} camera image"
        )


def crop_and_resize(image, crop: list[int], size: int) -> np.ndarray:
    """(size, size, 3) uint8: one (H, W, 3) uint8 image (an array or a PIL image) cropped to ``crop``
    (if any), then resized with antialiased bicubic filtering."""
    import numpy as np

    return preprocess_images(np.asarray(image)[None], size, crop)[0].permute(1, 2, 0).numpy()


def preprocess_images(images: np.ndarray, size: int, crop: list[int] | None = None) -> torch.Tensor:
    """(K, H, W, 3) uint8 -> (K, 3, size, size) uint8, cropped and resized as the training data was."""
    import numpy as np
    import torch

    if crop:
        check_crop(crop, images.shape[1:3])
        images = images[:, crop[1] : crop[3], crop[0] : crop[2]]
    return preprocess_pixels(torch.from_numpy(np.ascontiguousarray(images.transpose(0, 3, 1, 2))), size)


def preprocess_pixels(pixels: torch.Tensor, size: int, crop: list[int] | None = None) -> torch.Tensor:
    """(K, 3, H, W) uint8 tensor -> (K, 3, size, size) uint8: the same crop and resize as
    :func:`preprocess_images` (which calls it), for frames that are tensors already (LeRobot batches)."""
    import torch.nn.functional as functional

    if crop:
        check_crop(crop, tuple(pixels.shape[-2:]))
        pixels = pixels[..., crop[1] : crop[3], crop[0] : crop[2]]
    if pixels.shape[-2:] != (size, size):
        pixels = functional.interpolate(pixels, size=(size, size), mode="bicubic", antialias=True)
    return pixels


def smooth_pixels(pixels: torch.Tensor, sigma: float) -> torch.Tensor:
    """(K, 3, S, S) uint8 model inputs blurred by a Gaussian of ``sigma`` pixels (unchanged when 0): a
    scorer's ``smooth`` option."""
    if not sigma:
        return pixels
    import cv2
    import numpy as np
    import torch

    blurred = [
        cv2.GaussianBlur(image, (0, 0), sigmaX=sigma, borderType=cv2.BORDER_REFLECT)
        for image in np.ascontiguousarray(pixels.numpy().transpose(0, 2, 3, 1))
    ]
    return torch.from_numpy(np.ascontiguousarray(np.stack(blurred).transpose(0, 3, 1, 2)))


def normalise_images(images: torch.Tensor, mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """uint8 (B, 3, S, S) -> the model's normalised float input (open_clip's ToTensor + Normalize),
    computed in place on one new float tensor (never on the caller's)."""
    import torch

    return images.to(torch.float32, copy=True).div_(255.0).sub_(mean).div_(std)


def image_statistics(model) -> tuple[torch.Tensor, torch.Tensor]:
    """The model's image mean and std, (1, 3, 1, 1) each (open_clip's OpenAI values if it has none)."""
    import torch
    from open_clip.constants import OPENAI_DATASET_MEAN, OPENAI_DATASET_STD

    mean = getattr(model.visual, "image_mean", None) or OPENAI_DATASET_MEAN
    std = getattr(model.visual, "image_std", None) or OPENAI_DATASET_STD
    return torch.tensor(mean).view(1, 3, 1, 1), torch.tensor(std).view(1, 3, 1, 1)


def encode_frames(model, images: torch.Tensor, mean, std, device, batch_size: int = 256) -> torch.Tensor:
    """Image features of uint8 (N, 3, S, S) model inputs, ``batch_size`` per forward, on the CPU."""
    import torch

    features = []
    with torch.no_grad():
        for start in range(0, len(images), batch_size):
            batch = normalise_images(images[start : start + batch_size], mean, std).to(device)
            features.append(model.encode_image(batch).float().cpu())
    return torch.cat(features)
