"""The paper's feature-difference contrastive loss and its text accuracy A.

For a pair of frames (I1, y1), (I2, y2) of one task: h- = [h2 - h1, h1 - h2] and
T* = [T1, T2] if y2 > y1 else [T2, T1] (paper eq. for T*). The 2 x 2 cosine similarities between
h- and g* = text features of T*, times the logit scale, get CLIP's symmetric cross-entropy
with the diagonal as targets. With the fixed order g = [g(T1), g(T2)] that is: the first row
(h2 - h1) belongs to T1 when y2 > y1 and to T2 otherwise.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as functional


def pair_targets(y1: torch.Tensor, y2: torch.Tensor) -> torch.Tensor:
    """Index into [T1, T2] of the text matching h2 - h1: 0 (T1) if y2 > y1, else 1 (T2)."""
    return (~(y2 > y1)).long()


def feature_difference_loss(
    features1: torch.Tensor,
    features2: torch.Tensor,
    text_features: torch.Tensor,
    targets: torch.Tensor,
    logit_scale: torch.Tensor,
) -> torch.Tensor:
    """The paper's per-pair loss, averaged over a batch.

    Args:
        features1, features2: image features h1, h2, (B, E).
        text_features: per pair [g(T1), g(T2)] of its task, (B, 2, E).
        targets: ``pair_targets(y1, y2)``, (B,).
        logit_scale: CLIP's temperature, already exponentiated.
    """
    difference = features2 - features1
    differences = functional.normalize(torch.stack([difference, -difference], dim=1), dim=-1)  # h-: (B, 2, E)
    texts = functional.normalize(text_features, dim=-1)
    # g* = [g(T*1), g(T*2)]: swap T1/T2 where y2 <= y1, so the targets are the diagonal
    swap = targets.bool()
    ordered = torch.where(swap[:, None, None], texts.flip(1), texts)
    logits = logit_scale * differences @ ordered.transpose(1, 2)  # (B, 2, 2): rows h-, columns g*
    diagonal = torch.arange(2, device=logits.device).expand(len(logits), 2)
    image_to_text = functional.cross_entropy(logits.reshape(-1, 2), diagonal.reshape(-1))
    text_to_image = functional.cross_entropy(logits.transpose(1, 2).reshape(-1, 2), diagonal.reshape(-1))
    return (image_to_text + text_to_image) / 2


def in_batch_loss(
    features1: torch.Tensor,
    features2: torch.Tensor,
    all_text_features: torch.Tensor,
    positive_text: torch.Tensor,
    negative_text: torch.Tensor,
    logit_scale: torch.Tensor,
) -> torch.Tensor:
    """Option ``data.in_batch_negatives``: each difference against every prompt of every task.

    h2 - h1 must pick its positive text (T1 or T2 of its task, by the sign of y2 - y1) and
    h1 - h2 the other one, among all K distinct prompts of the run (B, E) x (K, E). Image to
    text direction only: a prompt has many positives in a batch, so the CLIP text-to-image
    term is not defined.
    """
    difference = functional.normalize(features2 - features1, dim=-1)
    texts = functional.normalize(all_text_features, dim=-1)
    logits = logit_scale * torch.cat([difference, -difference]) @ texts.T  # (2B, K)
    targets = torch.cat([positive_text, negative_text])
    return functional.cross_entropy(logits, targets)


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
