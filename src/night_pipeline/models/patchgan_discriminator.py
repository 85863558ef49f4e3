"""70x70 PatchGAN discriminator of pix2pix (conditional: it sees input and output concatenated).

``n_layers`` stride-2 4x4 convolutions (the first without normalisation), one stride-1 4x4 convolution to
``ndf * min(2**n_layers, 8)`` filters and a stride-1 4x4 convolution to one logit per patch; BatchNorm and
LeakyReLU(0.2). With 3 layers every output logit sees a 70x70 window of the input
(:func:`patchgan_receptive_field`).
"""

from __future__ import annotations

import torch
from torch import nn


def patchgan_layer_specs(n_layers: int = 3) -> list[tuple[int, int]]:
    """(kernel, stride) of the discriminator's convolutions in order."""
    return [(4, 2)] * n_layers + [(4, 1), (4, 1)]


def patchgan_receptive_field(n_layers: int = 3) -> int:
    """Receptive field in input pixels of one output logit: ``r <- (r - 1) * stride + kernel`` backwards."""
    field = 1
    for kernel, stride in reversed(patchgan_layer_specs(n_layers)):
        field = (field - 1) * stride + kernel
    return field


class PatchGANDiscriminator(nn.Module):
    """PatchGAN: a map of real/fake logits, one per overlapping input patch.

    Args:
        in_channels: channels seen (input + output channels for the conditional pix2pix discriminator).
        ndf: filters of the first layer.
        n_layers: stride-2 layers (3 gives the 70x70 PatchGAN).
    """

    def __init__(self, in_channels: int = 2, ndf: int = 64, n_layers: int = 3) -> None:
        super().__init__()
        self.in_channels, self.ndf, self.n_layers = in_channels, ndf, n_layers
        layers: list[nn.Module] = [
            nn.Conv2d(in_channels, ndf, 4, stride=2, padding=1),
            nn.LeakyReLU(0.2, True),
        ]
        mult = 1
        for n in range(1, n_layers):
            prev, mult = mult, min(2**n, 8)
            layers += [
                nn.Conv2d(ndf * prev, ndf * mult, 4, stride=2, padding=1, bias=False),
                nn.BatchNorm2d(ndf * mult),
                nn.LeakyReLU(0.2, True),
            ]
        prev, mult = mult, min(2**n_layers, 8)
        layers += [
            nn.Conv2d(ndf * prev, ndf * mult, 4, stride=1, padding=1, bias=False),
            nn.BatchNorm2d(ndf * mult),
            nn.LeakyReLU(0.2, True),
            nn.Conv2d(ndf * mult, 1, 4, stride=1, padding=1),
        ]
        self.model = nn.Sequential(*layers)

    @property
    def receptive_field(self) -> int:
        return patchgan_receptive_field(self.n_layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.model(x)
