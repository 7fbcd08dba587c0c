"""The paper's scoring functions: the similarity difference R1 - R2, a pair's a_t and text accuracy A.

R_i = cos(h[t] - h[t-1], g_i) with h the image features and g_i those of the texts T1, T2
(paper eq. for R_i); the closed-loop scorer, the move signal, validation during training and
the held-out evaluation all compute their numbers with these functions.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as functional


def similarity_difference(
    features_now: torch.Tensor, features_before: torch.Tensor, text_features: torch.Tensor
) -> torch.Tensor:
    """R1 - R2 with R_i = cos(h[t] - h[t-1], g_i) (paper eq. for R_i); text_features (2, E) or (B, 2, E)."""
    difference = functional.normalize(features_now - features_before, dim=-1)
    texts = functional.normalize(text_features, dim=-1)
    if texts.dim() == 2:
        similarity = difference @ texts.T
    else:
        similarity = torch.einsum("be,bke->bk", difference, texts)
    return similarity[:, 0] - similarity[:, 1]


def pair_correct(
    features1: torch.Tensor, features2: torch.Tensor, text_features: torch.Tensor, y1: torch.Tensor, y2: torch.Tensor
) -> torch.Tensor:
    """The paper's a_t per pair (bool): (R1 - R2)(y1 - y2) >= 0, R_i = cos(h1 - h2, g_i)."""
    return margin_correct(similarity_difference(features1, features2, text_features), y1, y2)


def margin_correct(margin: torch.Tensor, y1: torch.Tensor, y2: torch.Tensor) -> torch.Tensor:
    """a_t of each pair from its R1 - R2 (``similarity_difference``): the margin has the sign of y1 - y2."""
    return (margin.double() * (y1 - y2).double()) >= 0


def text_accuracy(
    features1: torch.Tensor, features2: torch.Tensor, text_features: torch.Tensor, y1: torch.Tensor, y2: torch.Tensor
) -> float:
    """The paper's A: the mean of a_t (``pair_correct``)."""
    return float(pair_correct(features1, features2, text_features, y1, y2).double().mean())


def binned_share(right, counted, values, edges, labels) -> dict[str, list]:
    """{label: [share of ``right`` among the ``counted`` items of the bin (None if none), count]},
    items binned by ``values`` into [edges[i], edges[i + 1]): A by |y2 - y1|, and the move
    signal's agreement by move size and by distance."""
    right, counted = np.asarray(right, dtype=bool), np.asarray(counted, dtype=bool)
    bins = np.searchsorted(np.asarray(edges[1:-1], dtype=np.float64), np.asarray(values), side="right")
    table = {}
    for number, label in enumerate(labels):
        inside = counted & (bins == number)
        count = int(inside.sum())
        table[label] = [float(right[inside].mean()) if count else None, count]
    return table
