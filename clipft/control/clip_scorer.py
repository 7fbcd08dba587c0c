"""The CLIP scorer: R1 - R2 = cos(h[t] - h[t-1], g1) - cos(h[t] - h[t-1], g2) for K trials at once.

Any open_clip model or checkpoint (zero-shot or fine-tuned) loads through the same code as
training (``clipft.models``). Each
camera image is encoded once (h[t] is kept as the next step's h[t-1]), all K images of a step go
through one batched forward, and the two prompts are encoded once per scorer. Images get exactly the training preprocessing
(``clipft.preprocess``): antialiased bicubic resize to the model's input size, then open_clip's
normalisation.
"""

from __future__ import annotations

import numpy as np
import torch

from clipft.models import ModelConfig, image_crop_of, load_model
from clipft.preprocess import image_statistics, normalise_images, preprocess_images, smooth_pixels
from clipft.scoring import similarity_difference


class ClipScorer:
    """Scores the last motion of each trial against a task's T1/T2 with an open_clip model."""

    needs_images = True

    def __init__(
        self,
        model_config: ModelConfig,
        t1: str,
        t2: str,
        name: str | None = None,
        device: str = "cpu",
        loaded=None,
    ):
        """``loaded``: the result of ``load_model(model_config)``, to score several tasks with one model."""
        self.model, _config, self.image_size, tokenizer = loaded if loaded is not None else load_model(model_config)
        self.model.eval().to(device)
        self.device = device
        self.name = name or model_config.pretrained or model_config.architecture
        self.mean, self.std = image_statistics(self.model)
        self.crop = image_crop_of(model_config)
        with torch.no_grad():
            self.text_features = self.model.encode_text(tokenizer([t1, t2]).to(device)).float().cpu()
        self._before: torch.Tensor | None = None
        self.reference = None
        """The training view at this model's input (``ViewReference``, set by ``clipft.scorers`` from a column's
        view_reference); with it each trial's view is calibrated (``clipft.control.view_calibration``)."""
        self._calibration = None
        self.smooth = 0.0
        """The Gaussian blur (pixels of the model's input) of every image before the model (0: off)."""

    def model_inputs(self, images: np.ndarray) -> torch.Tensor:
        """(K, 3, S, S) normalised float inputs of (K, H, W, 3) uint8 camera images: cropped,
        resized and normalised as in training."""
        return normalise_images(preprocess_images(images, self.image_size, self.crop), self.mean, self.std)

    def encode(self, images: np.ndarray) -> torch.Tensor:
        """Image features of (K, H, W, 3) uint8 camera images (cropped and resized here)."""
        return self.encode_inputs(self.model_inputs(images))

    @torch.no_grad()
    def encode_pixels(self, pixels: torch.Tensor) -> torch.Tensor:
        """Image features of (K, 3, S, S) uint8 model inputs, already cropped and resized (frames
        from ``load_task_frames`` with this scorer's crop)."""
        return self.encode_inputs(normalise_images(pixels, self.mean, self.std))

    @torch.no_grad()
    def encode_inputs(self, batch: torch.Tensor) -> torch.Tensor:
        """Image features of (K, 3, S, S) float inputs, already normalised (``normalise_images``)."""
        return self.model.encode_image(batch.to(self.device)).float().cpu()

    def observation_pixels(self, observation, rows: np.ndarray | None = None) -> torch.Tensor:
        """(K, 3, S, S) uint8 model inputs of an observation's images (of ``rows`` only, if given): taken
        as they are where the world rendered this model's view (``observation.image_view``: its crop at
        its input size), else cropped and resized here."""
        view = getattr(observation, "image_view", None)
        images = observation.images if rows is None else observation.images[rows]
        if view is None:
            return preprocess_images(images, self.image_size, self.crop)
        if view.size != self.image_size or list(view.crop) != list(self.crop):
            raise ValueError(
                f"the world rendered the view {view}, not this model's (crop {self.crop}, {self.image_size} px)"
            )
        return torch.from_numpy(np.ascontiguousarray(images.transpose(0, 3, 1, 2)))

    def encode_observation(self, observation, rows: np.ndarray | None = None) -> torch.Tensor:
        """Image features of an observation's images (of ``rows`` only, if given), smoothed (``smooth``) and
        each calibrated as its trial's first image was (with a view reference)."""
        pixels = smooth_pixels(self.observation_pixels(observation, rows), self.smooth)
        if self._calibration is not None:
            pixels = self._calibration.apply(pixels, rows)
        return self.encode_pixels(pixels)

    def reset(self, observation) -> None:
        pixels = smooth_pixels(self.observation_pixels(observation), self.smooth)
        self._calibration = None
        if self.reference is not None:
            from clipft.control.view_calibration import ViewCalibration

            self._calibration = ViewCalibration(self.reference)
            pixels = self._calibration.start(pixels)
        self._before = self.encode_pixels(pixels)

    def signal(self, observation) -> np.ndarray:
        """R1 - R2 per trial, (K,): the same numerator on every axis; 0 for retired trials
        (``observation.active``), whose images are not encoded again."""
        active = getattr(observation, "active", None)
        if active is None:
            now = self.encode_observation(observation)
        else:
            now = self._before.clone()
            if active.any():
                now[torch.from_numpy(active)] = self.encode_observation(observation, active)
        margin = similarity_difference(now, self._before, self.text_features)
        self._before = now
        return margin.numpy().astype(np.float64)
