"""ToDayGAN-style discriminator for one domain: a luminance branch and a gradient branch, outputs from
several layers.

ToDayGAN (Anoosheh et al. 2019) judges three views of an image: the colour image blurred (colour without
texture), the grayscale image (texture) and its gradients (edges). For one-channel frames the blurred-colour
branch carries no colour, only a blurred copy of the luminance, so it collapses into the luminance branch and
is left out; with ``in_channels=3`` a blurred-colour branch is added back. Each branch is a PatchGAN-like
stack whose last ``n_outputs`` stride-2 levels each emit a map of logits, so the loss sees
judgements at several
scales. :meth:`forward` returns the list of all maps (branch by branch, shallow to deep).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

_LUMA = (0.299, 0.587, 0.114)


class _Branch(nn.Module):
    def __init__(self, in_channels: int, ndf: int, n_layers: int, n_outputs: int) -> None:
        super().__init__()
        self.levels = nn.ModuleList()
        self.heads = nn.ModuleDict()
        channels, mult = in_channels, 1
        for n in range(n_layers):
            mult = min(2**n, 8)
            norm: list[nn.Module] = [nn.InstanceNorm2d(ndf * mult)] if n > 0 else []
            self.levels.append(
                nn.Sequential(
                    nn.Conv2d(channels, ndf * mult, 4, stride=2, padding=1), *norm, nn.LeakyReLU(0.2, True)
                )
            )
            channels = ndf * mult
            if n >= n_layers - n_outputs:
                self.heads[str(n)] = nn.Conv2d(channels, 1, 3, stride=1, padding=1)

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        out = []
        for n, level in enumerate(self.levels):
            x = level(x)
            if str(n) in self.heads:
                out.append(self.heads[str(n)](x))
        return out


class LuminanceGradientDiscriminator(nn.Module):
    """Per-domain discriminator with a luminance and a gradient (Sobel) branch (and a blurred colour
    branch for
    RGB), each emitting logit maps from its last ``n_outputs`` layers.

    Args:
        in_channels: 1 (grayscale) or 3 (RGB).
        ndf: filters of the first layer of each branch.
        n_layers: stride-2 layers per branch.
        n_outputs: how many of the deepest layers emit outputs.
    """

    def __init__(self, in_channels: int = 1, ndf: int = 64, n_layers: int = 4, n_outputs: int = 3) -> None:
        super().__init__()
        if in_channels not in (1, 3):
            raise ValueError(f"LuminanceGradientDiscriminator takes 1 or 3 channels, got {in_channels}")
        if not 1 <= n_outputs <= n_layers:
            raise ValueError(f"n_outputs must be in 1..n_layers={n_layers}, got {n_outputs}")
        self.in_channels = in_channels
        self.luminance = _Branch(1, ndf, n_layers, n_outputs)
        self.gradient = _Branch(2, ndf, n_layers, n_outputs)
        self.colour = _Branch(3, ndf, n_layers, n_outputs) if in_channels == 3 else None
        sobel_x = torch.tensor([[-1.0, 0.0, 1.0], [-2.0, 0.0, 2.0], [-1.0, 0.0, 1.0]]) / 4.0
        self.register_buffer("sobel", torch.stack([sobel_x, sobel_x.t()])[:, None], persistent=False)
        gauss = torch.tensor([1.0, 4.0, 6.0, 4.0, 1.0])
        gauss = torch.outer(gauss, gauss) / gauss.sum() ** 2
        self.register_buffer("blur", gauss.expand(3, 1, 5, 5).clone(), persistent=False)

    def luminance_of(self, x: torch.Tensor) -> torch.Tensor:
        if self.in_channels == 1:
            return x
        weights = torch.tensor(_LUMA, dtype=x.dtype, device=x.device).view(1, 3, 1, 1)
        return (x * weights).sum(1, keepdim=True)

    def gradients_of(self, luma: torch.Tensor) -> torch.Tensor:
        return F.conv2d(F.pad(luma, (1, 1, 1, 1), mode="replicate"), self.sobel)

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        luma = self.luminance_of(x)
        outputs = self.luminance(luma) + self.gradient(self.gradients_of(luma))
        if self.colour is not None:
            outputs += self.colour(F.conv2d(F.pad(x, (2, 2, 2, 2), mode="replicate"), self.blur, groups=3))
        return outputs
