"""The paper's feature-difference contrastive loss, and a batch's loss in one forward.

For a pair of frames (I1, y1), (I2, y2) of one task: h- = [h2 - h1, h1 - h2] and
T* = [T1, T2] if y2 > y1 else [T2, T1] (paper eq. for T*). The 2 x 2 cosine similarities between
h- and g* = text features of T*, times the logit scale, get CLIP's symmetric cross-entropy
with the diagonal as targets. With the fixed order g = [g(T1), g(T2)] that is: the first row
(h2 - h1) belongs to T1 when y2 > y1 and to T2 otherwise. The scoring functions (R1 - R2, A)
are in ``clipft.scoring``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
import torch.nn.functional as functional

from clipft.scoring import similarity_difference

if TYPE_CHECKING:
    from clipft.train.batches import PairBatch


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


class PairEncoder(torch.nn.Module):
    """CLIP's unnormalised image and text features in one forward (what accelerate/DDP wrap).

    open_clip's own forward normalises the features; the paper's loss needs h2 - h1 of the
    raw image features, and a wrapped forward is what keeps gradient sync correct under DDP.
    """

    def __init__(self, clip):
        super().__init__()
        self.clip = clip

    def forward(self, images: torch.Tensor, tokens: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        return self.clip.encode_image(images), self.clip.encode_text(tokens), self.clip.logit_scale.exp()


def pair_loss(
    encoder,
    pairs: PairBatch,
    tokens: torch.Tensor,
    text_rows: torch.Tensor,
    device,
    in_batch_negatives: bool,
    tie_weight: float = 0.0,
):
    """Encode every image of the batch in one forward and the prompts once; return (loss, logit scale).

    With tie pairs the loss adds ``tie_weight`` x the mean of (R1 - R2 - target)^2 over them: moves
    of the arm alone (target 0, neither text) and graded move pairs (``data.move_gain``)."""
    features, text_features, scale = encoder(pairs.images.to(device, non_blocking=True), tokens)
    features1, features2 = features[pairs.first.to(device)], features[pairs.second.to(device)]
    targets = pair_targets(pairs.y1, pairs.y2).to(device)
    pair_rows = text_rows[pairs.task_index.to(device)]
    if in_batch_negatives:
        positive = pair_rows.gather(1, targets[:, None]).squeeze(1)
        negative = pair_rows.gather(1, (1 - targets)[:, None]).squeeze(1)
        loss = in_batch_loss(features1, features2, text_features, positive, negative, scale)
    else:
        loss = feature_difference_loss(features1, features2, text_features[pair_rows], targets, scale)
    if pairs.tie_task is not None:
        margin = similarity_difference(
            features[pairs.tie_second.to(device)],
            features[pairs.tie_first.to(device)],
            text_features[text_rows[pairs.tie_task.to(device)]],
        )
        target = 0.0 if pairs.tie_target is None else pairs.tie_target.to(device, margin.dtype)
        loss = loss + tie_weight * (margin - target).pow(2).mean()
    return loss, scale
