"""View calibration (clipft.control.view_calibration): a trial's bumped, relit view is brought back to the
training view with one correction for all its images; a clip column takes it from its training datasets."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
import torch

from clipft.control.view_calibration import ViewCalibration, ViewReference
from clipft.errors import ConfigError
from clipft.scorers import ScorerConfig

SIDE = 64


def scene(square: tuple[int, int] | None) -> np.ndarray:
    """(3, S, S) uint8: a still background with edges and blobs, and a moving dark square at ``square``."""
    rng = np.random.default_rng(0)
    background = cv2.GaussianBlur(rng.uniform(60, 200, (SIDE, SIDE, 3)).astype(np.float32), (0, 0), 3)
    background[:10] = 10  # a dark band, as the twins' far wall
    background[40:46, 20:44] = 240
    image = background.copy()
    if square is not None:
        row, column = square
        image[row : row + 6, column : column + 6] = (30, 20, 120)
    return np.clip(image, 0, 255).astype(np.uint8).transpose(2, 0, 1)


def bumped(image: np.ndarray, angle: float, shift: tuple[float, float], gain, offset) -> np.ndarray:
    """The image seen by a camera turned by ``angle`` degrees and shifted by ``shift`` px, under a light of
    per-channel ``gain`` and ``offset``."""
    warp = cv2.getRotationMatrix2D((SIDE / 2, SIDE / 2), angle, 1.0)
    warp[:, 2] += shift
    moved = cv2.warpAffine(image.transpose(1, 2, 0), warp, (SIDE, SIDE), borderMode=cv2.BORDER_REPLICATE)
    lit = moved.astype(np.float64) * np.asarray(gain) + np.asarray(offset)
    return np.clip(lit, 0, 255).astype(np.uint8).transpose(2, 0, 1)


def batch(*images: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.stack(images))


def error(a: torch.Tensor | np.ndarray, b: np.ndarray) -> float:
    """Mean absolute difference of the image centres (the borders a warp fills in left out)."""
    a = a.numpy() if isinstance(a, torch.Tensor) else a
    return float(np.abs(a.astype(float) - b.astype(float))[..., 8:-8, 8:-8].mean())


def training_frames() -> torch.Tensor:
    """The training view: the square at 50 places on the still background."""
    return batch(*(scene((row, column)) for row in range(14, 34, 4) for column in range(4, 54, 5)))


@pytest.fixture(scope="module")
def reference() -> ViewReference:
    return ViewReference.of_frames(training_frames())


def test_the_reference_is_the_still_background_and_the_frames_colours(reference):
    from clipft.control.view_calibration import grey

    assert reference.image.shape == (SIDE, SIDE) and reference.mean.shape == reference.std.shape == (3,)
    assert np.abs(reference.image - grey(scene(None))).mean() < 0.01  # the moving square is gone
    frames = training_frames().numpy().astype(float)  # each channel's mean and spread over every pixel
    np.testing.assert_allclose(reference.mean, frames.mean(axis=(0, 2, 3)))
    np.testing.assert_allclose(reference.std, frames.transpose(1, 0, 2, 3).reshape(3, -1).std(axis=1))


def test_a_bumped_relit_trial_is_brought_back_with_one_correction_for_all_its_images(reference):
    first, later = scene((20, 10)), scene((24, 30))
    look = {"angle": 2.5, "shift": (2.0, -1.5), "gain": (1.3, 1.2, 0.9), "offset": (-20, 5, 15)}
    calibration = ViewCalibration(reference)
    corrected = calibration.start(batch(bumped(first, **look)))
    assert error(corrected[0], first) < error(bumped(first, **look), first) / 4
    corrected_later = calibration.apply(batch(bumped(later, **look)))
    assert error(corrected_later[0], later) < error(bumped(later, **look), later) / 4
    # the change between two frames is the motion's: the square, not the light or the camera
    # one field for the trial: the still background stays still between its frames
    moved = cv2.dilate(
        (np.abs(later.astype(float) - first.astype(float)).sum(axis=0) > 0).astype(np.uint8), None, iterations=3
    )
    change = np.abs(corrected_later[0].numpy().astype(float) - corrected[0].numpy().astype(float)).sum(axis=0)
    assert change[moved == 0].max() == 0


def test_a_view_as_trained_is_left_almost_as_it_is(reference):
    first = scene((20, 10))
    corrected = ViewCalibration(reference).start(batch(first))
    assert error(corrected[0], first) < 3.0


def test_each_trial_keeps_its_own_correction_when_others_retire(reference):
    first = scene((20, 10))
    looks = [
        {"angle": 2.0, "shift": (1.0, 1.0), "gain": (1.2, 1.2, 1.2), "offset": (0, 0, 0)},
        {"angle": -2.0, "shift": (-2.0, 0.5), "gain": (0.8, 0.9, 1.1), "offset": (10, 0, -10)},
    ]
    calibration = ViewCalibration(reference)
    calibration.start(batch(*(bumped(first, **look) for look in looks)))
    later = batch(*(bumped(scene((24, 30)), **look) for look in looks))
    both = calibration.apply(later)
    assert torch.equal(calibration.apply(later[1:], np.array([False, True]))[0], both[1])
    assert torch.equal(calibration.apply(later[1:], np.array([1]))[0], both[1])


def test_view_reference_is_for_clip_columns_of_datasets(tmp_path):
    with pytest.raises(ConfigError, match=r"^scorer 'Goal': view_reference is for kind clip columns, not kind goal$"):
        ScorerConfig(name="Goal", kind="goal", view_reference=[str(tmp_path)]).validate()
    with pytest.raises(ConfigError, match=r"view_reference .* is not a clipft dataset \(meta/clipft.json is missing\)"):
        ScorerConfig(name="tiny", kind="clip", view_reference=[str(tmp_path)]).validate()


def test_smooth_is_a_blur_of_clip_columns_in_model_input_pixels():
    from clipft.preprocess import smooth_pixels

    with pytest.raises(ConfigError, match=r"^scorer 'Goal': smooth is for kind clip columns, not kind goal$"):
        ScorerConfig(name="Goal", kind="goal", smooth=1.0).validate()
    with pytest.raises(ConfigError, match=r"^scorer 'tiny': smooth is a blur in pixels from 0 \(off\) to 8, got -1.0$"):
        ScorerConfig(name="tiny", kind="clip", smooth=-1.0).validate()
    noisy = np.clip(np.random.default_rng(0).normal(128, 10, (2, 3, SIDE, SIDE)), 0, 255).astype(np.uint8)
    pixels = torch.from_numpy(noisy)
    assert smooth_pixels(pixels, 0.0) is pixels
    smoothed = smooth_pixels(pixels, 1.5).numpy().astype(float)
    assert smoothed.shape == noisy.shape and smoothed.std() < noisy.std() / 3
    assert abs(smoothed.mean() - noisy.mean()) < 0.5


@pytest.mark.metaworld
def test_a_clip_column_calibrates_each_trial_to_its_tasks_training_view(tmp_path, tiny_weights):
    from conftest import Progress

    from clipft.collect.collector import collect
    from clipft.collect.config import CollectConfig
    from clipft.models import ModelConfig
    from clipft.scorers import build_scorer, load_scorer_models
    from clipft.tasks import PAPER_TASKS

    collect(
        CollectConfig(task="drawer-open", samples=20, image_size=64, output=str(tmp_path), workers=1),
        progress_factory=Progress(),
    )
    column = ScorerConfig(
        name="tiny",
        kind="clip",
        model=ModelConfig(architecture="clipft-tiny-p16-112", pretrained=tiny_weights),
        view_reference=[str(tmp_path / "drawer-open")],
    )
    column.validate()
    loaded = load_scorer_models([column])
    scorer = build_scorer(column, PAPER_TASKS["drawer-open"], loaded)
    assert scorer.reference.image.shape == (112, 112)  # the model's input, not the stored 64-px images

    @dataclasses.dataclass
    class Seen:
        images: np.ndarray

    rng = np.random.default_rng(0)
    first, second = (rng.integers(0, 256, (2, 224, 224, 3), dtype=np.uint8) for _ in range(2))
    scorer.reset(Seen(first))
    calibrated = scorer.signal(Seen(second))
    plain = build_scorer(dataclasses.replace(column, view_reference=[]), PAPER_TASKS["drawer-open"], loaded)
    plain.reset(Seen(first))
    assert calibrated.shape == (2,) and not np.allclose(plain.signal(Seen(second)), calibrated)
    smoothed = build_scorer(dataclasses.replace(column, smooth=1.0), PAPER_TASKS["drawer-open"], loaded)
    assert smoothed.smooth == 1.0 and smoothed.reference.std.max() < scorer.reference.std.max()  # smoothed frames
    smoothed.reset(Seen(first))
    assert not np.allclose(smoothed.signal(Seen(second)), calibrated)
    with pytest.raises(
        ConfigError, match=r"view_reference: no dataset of the task 'open a door.*found: 'open a drawer"
    ):
        build_scorer(column, PAPER_TASKS["door-open"], loaded)


def shaded(image: np.ndarray, left: float, right: float) -> np.ndarray:
    """The image under a light from one side: brightness falling from ``left`` to ``right`` across the view."""
    ramp = np.linspace(left, right, SIDE)[None, None, :]
    return np.clip(image.astype(np.float64) * ramp, 0, 255).astype(np.uint8)


def test_a_light_from_one_side_is_evened_out_by_the_gain_field(reference, monkeypatch):
    import clipft.control.view_calibration as view_calibration

    first, later = scene((20, 10)), scene((24, 30))
    calibration = ViewCalibration(reference)
    corrected = calibration.start(batch(shaded(first, 1.4, 0.7)))
    corrected_later = calibration.apply(batch(shaded(later, 1.4, 0.7)))
    monkeypatch.setattr(view_calibration, "FIELD_RANGE", (1.0, 1.0))  # gain and offset alone
    global_only = ViewCalibration(reference).start(batch(shaded(first, 1.4, 0.7)))
    assert error(corrected[0], first) < error(global_only[0], first) / 2
    assert error(corrected_later[0], later) < error(shaded(later, 1.4, 0.7), later) / 2.5
    # one field for the trial: the still background stays still between its frames
    moved = cv2.dilate(
        (np.abs(later.astype(float) - first.astype(float)).sum(axis=0) > 0).astype(np.uint8), None, iterations=3
    )
    change = np.abs(corrected_later[0].numpy().astype(float) - corrected[0].numpy().astype(float)).sum(axis=0)
    assert change[moved == 0].max() == 0
