"""Score frames with a clipft model: load it once, then score frame pairs or whole episodes.

The signal of a frame pair is the paper's R1 - R2 with R_i = cos(h[t] - h[t-1], g_i) (h image
features, g_i the features of the texts T1/T2), computed by the closed-loop scorer's own code
(``ClipScorer``: the same crop, bicubic resize and normalisation as training). An episode's
progress is the signal accumulated from its first frame.

Example::

    from clipft.models import ModelConfig
    from clipft.score import ProgressModel

    model = ProgressModel(
        ModelConfig(architecture="clipft-tiny-p16-112", pretrained="local-dir:outputs/demo/run/export"),
        t1="open a drawer with a drawer handle", t2="close a drawer with a drawer handle",
    )
    scores = model.score_episode(frames)    # frames: (N, H, W, 3) uint8
    scores.progress                          # (N,): 0 at the first frame
    model.score_pairs(before, after)         # (K,) R1 - R2 of K pairs
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as functional

from clipft.control.clip_scorer import ClipScorer
from clipft.models import ModelConfig
from clipft.scoring import similarity_difference


@dataclass
class EpisodeScores:
    """The scores of one episode of N frames (index 0 has no frame before it)."""

    signal: np.ndarray
    """(N,) R1 - R2 of frame t against frame t - 1; NaN at t = 0."""
    progress: np.ndarray
    """(N,) the signal summed from the first frame: 0 at t = 0."""
    similarities: np.ndarray
    """(N, 2) R1 and R2 (the single-text rewards cos(h[t] - h[t-1], g_i)); NaN at t = 0."""


class ProgressModel:
    """A clipft model and two texts: the signal R1 - R2 of frame pairs, the progress of episodes.

    ``t1`` is the instruction (progress rises while it is being done), ``t2`` its opposite.
    Images are (N, H, W, 3) uint8 arrays of any size; each is cropped (the export's crop, if it
    recorded one) and resized to the model's input exactly as in training.
    """

    def __init__(
        self, model: ModelConfig, t1: str, t2: str, device: str = "cpu", batch_size: int = 64, loaded=None
    ) -> None:
        """``loaded``: the result of ``clipft.models.load_model(model)``, to share one loaded model."""
        if not t1.strip() or not t2.strip() or t1.strip() == t2.strip():
            raise ValueError(f"T1 and T2 must be two different non-empty texts, got {t1!r} and {t2!r}")
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        if loaded is None:
            from clipft.models import load_model

            loaded = load_model(model)
        self._loaded = loaded
        self.scorer = ClipScorer(model, t1, t2, device=device, loaded=loaded)
        self.model_config = model
        self.t1, self.t2 = t1, t2
        self.device = device
        self.batch_size = batch_size

    def with_texts(self, t1: str, t2: str) -> ProgressModel:
        """The same loaded model scoring against other texts (no second load)."""
        return ProgressModel(self.model_config, t1, t2, self.device, self.batch_size, loaded=self._loaded)

    @property
    def name(self) -> str:
        return self.scorer.name

    @property
    def text_features(self) -> torch.Tensor:
        """(2, E) features of [T1, T2]."""
        return self.scorer.text_features

    def encode(self, images: np.ndarray) -> torch.Tensor:
        """(N, E) image features of (N, H, W, 3) uint8 images, ``batch_size`` images per forward.

        The next batch is cropped, resized and normalised in a background thread while the model
        encodes the current one (both release the GIL), as a DataLoader worker would.
        """
        if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
            raise ValueError(f"images must be a (N, H, W, 3) uint8 array, got {images.dtype} {images.shape}")
        if len(images) <= self.batch_size:
            return self.scorer.encode(images)
        from concurrent.futures import ThreadPoolExecutor

        scorer = self.scorer

        def preprocess(start: int) -> torch.Tensor:
            return scorer.model_inputs(images[start : start + self.batch_size])

        starts = list(range(0, len(images), self.batch_size))
        parts = []
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="clipft-score") as pool:
            pending = pool.submit(preprocess, starts[0])
            for following in [*starts[1:], None]:
                inputs = pending.result()
                if following is not None:
                    pending = pool.submit(preprocess, following)
                parts.append(scorer.encode_inputs(inputs))
        return torch.cat(parts)

    def signal_of_features(self, features_now: torch.Tensor, features_before: torch.Tensor) -> np.ndarray:
        """(K,) R1 - R2 of K feature pairs."""
        return similarity_difference(features_now, features_before, self.text_features).numpy().astype(np.float64)

    def similarities_of_features(self, features_now: torch.Tensor, features_before: torch.Tensor) -> np.ndarray:
        """(K, 2) R1 and R2 of K feature pairs: cos(h[t] - h[t-1], g_i)."""
        difference = functional.normalize(features_now - features_before, dim=-1)
        return (difference @ functional.normalize(self.text_features, dim=-1).T).numpy().astype(np.float64)

    def score_pairs(self, before: np.ndarray, after: np.ndarray) -> np.ndarray:
        """(K,) R1 - R2 of K frame pairs: ``before[k]`` then ``after[k]``, both (K, H, W, 3) uint8."""
        if len(before) != len(after):
            raise ValueError(f"score_pairs needs as many frames before as after, got {len(before)} and {len(after)}")
        return self.signal_of_features(self.encode(after), self.encode(before))

    def score_episode(self, frames: np.ndarray) -> EpisodeScores:
        """Scores of consecutive frames (N, H, W, 3) uint8: each frame encoded once."""
        features = self.encode(frames)
        signal = np.full(len(frames), np.nan)
        similarities = np.full((len(frames), 2), np.nan)
        if len(frames) > 1:
            signal[1:] = self.signal_of_features(features[1:], features[:-1])
            similarities[1:] = self.similarities_of_features(features[1:], features[:-1])
        progress = np.concatenate([[0.0], np.cumsum(signal[1:])]) if len(frames) else np.zeros(0)
        return EpisodeScores(signal=signal, progress=progress, similarities=similarities)
