"""The CLIP scorer: training-identical preprocessing, one batched forward per step, R1 - R2."""

from dataclasses import dataclass

import numpy as np
import pytest
import torch

from clipft.control.clip_scorer import ClipScorer
from clipft.models import ModelConfig
from clipft.preprocess import normalise_images, preprocess_images
from clipft.scoring import similarity_difference


@dataclass
class Seen:
    images: np.ndarray


@pytest.fixture(scope="module")
def scorer():
    torch.manual_seed(0)
    return ClipScorer(
        ModelConfig(architecture="clipft-tiny-p16-112"),
        "open a drawer with a drawer handle",
        "close a drawer with a drawer handle",
    )


def test_signal_is_r1_minus_r2_with_one_forward_per_step(scorer, monkeypatch):
    rng = np.random.default_rng(0)
    first, second = (rng.integers(0, 256, (4, 224, 224, 3), dtype=np.uint8) for _ in range(2))
    calls = []
    original = scorer.model.encode_image
    monkeypatch.setattr(scorer.model, "encode_image", lambda batch: calls.append(len(batch)) or original(batch))
    scorer.reset(Seen(first))
    signal = scorer.signal(Seen(second))
    assert calls == [4, 4]  # each image encoded once, the K images of a step in one batch
    expected = similarity_difference(scorer.encode(second), scorer.encode(first), scorer.text_features)
    np.testing.assert_allclose(signal, expected.numpy(), rtol=1e-5, atol=1e-6)
    assert signal.shape == (4,)


def test_preprocessing_matches_the_training_pipeline(scorer):
    import io

    from PIL import Image

    from clipft.train.data import _decode

    image = np.random.default_rng(1).integers(0, 256, (224, 224, 3), dtype=np.uint8)
    png = io.BytesIO()
    Image.fromarray(image).save(png, format="png")
    training = torch.from_numpy(_decode(png.getvalue(), 112))[None]
    np.testing.assert_array_equal(preprocess_images(image[None], 112).numpy(), training.numpy())
    with torch.no_grad():
        expected = scorer.model.encode_image(normalise_images(training, scorer.mean, scorer.std))
    torch.testing.assert_close(scorer.encode(image[None]), expected)


def test_clip_columns_share_a_loaded_model_and_build_clip_scorers():
    from clipft.eval.config import EvalConfig
    from clipft.scorers import ScorerConfig, build_scorer, load_scorer_models
    from clipft.tasks import TASKS

    first = ModelConfig(architecture="clipft-tiny-p16-112")
    columns = [
        ScorerConfig(name="one", kind="clip", model=first),
        ScorerConfig(name="two", kind="clip", model=first, follow=True),
        ScorerConfig(name="Goal"),
    ]
    loaded = load_scorer_models(columns)
    assert sorted(loaded) == ["one", "two"] and loaded["one"][0] is loaded["two"][0]  # loaded once
    task = TASKS["box-rearrangement"]
    assert isinstance(build_scorer(columns[0], task, loaded), ClipScorer)
    assert build_scorer(columns[1], task, loaded).image_size == 112
    assert load_scorer_models(columns, {"two"}).keys() == {"two"}
    bad = EvalConfig(tasks="box-rearrangement", scorers=[ScorerConfig(kind="clip", model=ModelConfig("nope"))])
    with pytest.raises(ValueError, match="'nope' is not an open_clip architecture"):
        bad.validate()


@dataclass
class SeenActive:
    images: np.ndarray
    active: np.ndarray


def test_retired_trials_are_not_encoded_and_get_no_signal(scorer, monkeypatch):
    rng = np.random.default_rng(2)
    first, second = (rng.integers(0, 256, (3, 224, 224, 3), dtype=np.uint8) for _ in range(2))
    scorer.reset(Seen(first))
    full = scorer.signal(Seen(second))
    calls = []
    original = scorer.model.encode_image
    monkeypatch.setattr(scorer.model, "encode_image", lambda batch: calls.append(len(batch)) or original(batch))
    scorer.reset(Seen(first))
    active = np.array([True, False, True])
    signal = scorer.signal(SeenActive(second, active))
    assert calls == [3, 2]  # the retired trial's image is not encoded
    assert signal[1] == 0.0
    np.testing.assert_allclose(signal[active], full[active], rtol=1e-4, atol=1e-6)
