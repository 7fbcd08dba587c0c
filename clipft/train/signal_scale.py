"""Scale a model's signal R1 - R2 in its weights, its sign kept (``TrainConfig.signal_scale``).

R1 - R2 = cos(d, g1) - cos(d, g2) is scale-free in the image features: its size is set by the angle
between the two prompts' features g1 and g2, which contrastive training opens wide. A common offset c
added to every text feature closes it: with c chosen so that each task's |g1 + c| = |g2 + c| (one linear
constraint per prompt pair) plus a free part u orthogonal to every prompt's features,

    R1 - R2 = d . ((g1 + c) - (g2 + c)) / |g + c| = d . (g1 - g2) / |g + c|,

the trained direction g1 - g2 over a norm that grows with |u|. The offset lives in the text tower's final
LayerNorm bias (text features are ln_final(x)[eot] @ text_projection), so plain open_clip loads the
checkpoint unchanged. Not the paper's: it sets the signal's size beside the paper's approach term.
"""

from __future__ import annotations

import math

import torch

from clipft.errors import ConfigError


def _projection(model) -> torch.Tensor | None:
    """The text features' linear map of ln_final's output, as a (width, embed) float64 CPU matrix (None: none)."""
    projection = getattr(model, "text_projection", None)
    if projection is None:
        return None
    weight = projection.weight.detach().T if isinstance(projection, torch.nn.Linear) else projection.detach()
    return weight.double().cpu()


def _gains(features: torch.Tensor, offset: torch.Tensor) -> torch.Tensor:
    """Per prompt pair, |unit(g1 + c) - unit(g2 + c)| / |unit(g1) - unit(g2)|: how much the offset
    shrinks the signal's size. ``features`` (pairs, 2, embed)."""
    unit = torch.nn.functional.normalize
    before = (unit(features[:, 0], dim=-1) - unit(features[:, 1], dim=-1)).norm(dim=-1)
    after = (unit(features[:, 0] + offset, dim=-1) - unit(features[:, 1] + offset, dim=-1)).norm(dim=-1)
    return after / before


@torch.no_grad()
def scale_signal(model, tokenizer, tasks, scale: float) -> dict[str, float]:
    """Shift ``model``'s ln_final bias so that the mean over ``tasks`` (their t1/t2) of the signal's
    gain is ``scale``; return each task's gain (the size of its R1 - R2 after / before)."""
    ln_final = getattr(model, "ln_final", None)
    if ln_final is None or getattr(ln_final, "bias", None) is None or not hasattr(model, "encode_text"):
        raise ConfigError(
            "signal_scale needs an open_clip text tower whose final LayerNorm has a bias (model.ln_final); "
            f"{type(model).__name__} has none: use signal_scale 1 (off)"
        )
    texts = [text for task in tasks for text in (task.t1, task.t2)]
    device, training = ln_final.bias.device, model.training
    model.eval()
    # the algebra runs on the CPU in float64 (CUDA's lstsq has no rank-revealing driver)
    features = model.encode_text(tokenizer(texts).to(device)).double().cpu().reshape(len(tasks), 2, -1)
    if len(texts) >= features.shape[-1]:
        raise ConfigError(
            f"signal_scale: {len(tasks)} prompt pairs span the text features' {features.shape[-1]} dimensions; "
            "no offset orthogonal to them exists (use fewer tasks or signal_scale 1)"
        )
    g1, g2 = features[:, 0], features[:, 1]
    # equal norms per pair: c . (g1 - g2) = (|g2|^2 - |g1|^2) / 2, its least-norm solution
    rows, targets = g1 - g2, (g2.pow(2).sum(-1) - g1.pow(2).sum(-1)) / 2
    base = torch.linalg.lstsq(rows, targets.unsqueeze(-1), driver="gelsd").solution.squeeze(-1)
    # the free part: orthogonal to every prompt's features (the last right singular vector of their span)
    free = torch.linalg.svd(torch.cat([g1, g2]), full_matrices=True).Vh[-1]
    base = base - free * (base @ free)
    if (floor := float(_gains(features, base).mean())) <= scale:
        raise ConfigError(
            f"signal_scale {scale}: the offset that equalises the prompts' norms already gives {floor:.3g}; "
            "ask for a smaller scale or 1 (off)"
        )
    low, high = 0.0, 1.0
    while _gains(features, base + high * free).mean() > scale:  # grow until the mean gain is below scale
        high *= 2
        if high > 1e12:
            raise ConfigError(f"signal_scale {scale}: no offset reaches it")
    for _ in range(200):  # bisection on the free part's length
        middle = (low + high) / 2
        low, high = (middle, high) if _gains(features, base + middle * free).mean() > scale else (low, middle)
    offset = base + high * free
    weight = _projection(model)
    if weight is None:
        shift = offset
    else:  # ln_final's shift delta with delta @ weight = offset
        shift = torch.linalg.lstsq(weight.T, offset.unsqueeze(-1), driver="gelsd").solution.squeeze(-1)
    shift = shift.to(device=device, dtype=ln_final.bias.dtype)
    ln_final.bias.add_(shift)
    moved = model.encode_text(tokenizer(texts).to(device)).double().cpu().reshape(len(tasks), 2, -1)
    model.train(training)
    error = (moved - features - offset).norm() / offset.norm()
    if not math.isfinite(float(error)) or error > 1e-3:
        ln_final.bias.sub_(shift)
        raise ConfigError(
            f"signal_scale: the text tower did not carry the offset (relative error {float(error):.2g}); "
            "its text projection is not invertible"
        )
    gains = _gains(features, offset)
    return {task.name: float(gain) for task, gain in zip(tasks, gains, strict=True)}
