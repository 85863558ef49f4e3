"""Random jitter and flip applied identically to both sides of a pair.

Night and day are stacked along the channel axis before the random crop and flip, so whatever is drawn moves
both the same way. ``load_size`` larger than the crop reproduces pix2pix's ``resize_and_crop`` jitter
(resize up, random crop back); ``None`` or equal to the crop means no rescaling (the thesis's 128-px crops).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def jitter_flip_pairs(
    night: torch.Tensor, day: torch.Tensor, load_size: int | None, flip: bool, generator: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """Apply one random (resize-)crop and horizontal flip per sample to ``night`` and ``day`` (N, C, H, W)."""
    n, c_night, h, w = night.shape
    both = torch.cat([night, day], 1)
    if load_size is not None and load_size > min(h, w):
        new_h, new_w = round(h * load_size / min(h, w)), round(w * load_size / min(h, w))
        both = F.interpolate(both, size=(new_h, new_w), mode="bicubic", align_corners=False).clamp_(-1, 1)
        out = []
        for i in range(n):
            top = int(torch.randint(0, new_h - h + 1, (1,), generator=generator))
            left = int(torch.randint(0, new_w - w + 1, (1,), generator=generator))
            out.append(both[i : i + 1, :, top : top + h, left : left + w])
        both = torch.cat(out, 0)
    if flip:
        mask = torch.rand(n, generator=generator) < 0.5
        if mask.any():
            both = both.clone()
            both[mask] = both[mask].flip(-1)
    return both[:, :c_night].contiguous(), both[:, c_night:].contiguous()
