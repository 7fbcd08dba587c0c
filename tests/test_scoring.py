"""The paper's scoring functions (R1 - R2, a_t, text accuracy A) on hand-made features."""

import pytest
import torch

from clipft.scoring import similarity_difference, text_accuracy


def test_text_accuracy_on_hand_made_features():
    g = torch.tensor([[1.0, 0.0], [-1.0, 0.0]])
    h1 = torch.tensor([[1.0, 0.0], [0.0, 0.0], [0.0, 0.0], [2.0, 1.0]])
    h2 = torch.tensor([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 1.0]])
    y1 = torch.tensor([-0.1, -0.1, -0.3, -0.2])  # pair 0: 1 nearer, h1 - h2 along g1 -> right
    y2 = torch.tensor(
        [-0.2, -0.2, -0.1, -0.2]
    )  # pair 1: 1 nearer but h1 - h2 along g2 -> wrong; pair 2 right; pair 3 tie -> right
    assert similarity_difference(h1[:1], h2[:1], g).item() == pytest.approx(2.0)
    assert text_accuracy(h1, h2, g, y1, y2) == pytest.approx(0.75)
