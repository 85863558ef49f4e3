"""GAN losses: the vanilla (BCE-with-logits) loss of pix2pix, the relativistic least-squares loss and the
SmoothL1 cycle loss of ToDayGAN."""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F


def vanilla_gan_loss(logits: torch.Tensor, target_is_real: bool) -> torch.Tensor:
    """BCE with logits against an all-ones (real) or all-zeros (fake) target of the logits' shape."""
    target = torch.full_like(logits, 1.0 if target_is_real else 0.0)
    return F.binary_cross_entropy_with_logits(logits, target)


def _as_list(x: torch.Tensor | Sequence[torch.Tensor]) -> list[torch.Tensor]:
    return [x] if isinstance(x, torch.Tensor) else list(x)


def relativistic_lsgan_d_loss(
    pred_real: torch.Tensor | Sequence[torch.Tensor], pred_fake: torch.Tensor | Sequence[torch.Tensor]
) -> torch.Tensor:
    """Relativistic average least-squares loss of the discriminator, summed over output maps:
    ``0.5 * (mean((D(r) - mean(D(f)) - 1)^2) + mean((D(f) - mean(D(r)) + 1)^2))`` per map."""
    total = 0.0
    for r, f in zip(_as_list(pred_real), _as_list(pred_fake), strict=True):
        total = total + 0.5 * (((r - f.mean() - 1.0) ** 2).mean() + ((f - r.mean() + 1.0) ** 2).mean())
    return total


def relativistic_lsgan_g_loss(
    pred_real: torch.Tensor | Sequence[torch.Tensor], pred_fake: torch.Tensor | Sequence[torch.Tensor]
) -> torch.Tensor:
    """The generator's side: the roles swapped,
    ``0.5 * (mean((D(f) - mean(D(r)) - 1)^2) + mean((D(r) - mean(D(f)) + 1)^2))`` per map, summed."""
    return relativistic_lsgan_d_loss(pred_fake, pred_real)


def cycle_loss(reconstructed: torch.Tensor, original: torch.Tensor, weight: float = 10.0) -> torch.Tensor:
    """``weight`` times the SmoothL1 (Huber, beta 1) distance between an image and its round trip."""
    return weight * F.smooth_l1_loss(reconstructed, original)
