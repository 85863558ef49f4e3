"""ToDayGAN / ComboGAN-style two-domain generator: one encoder and one decoder per domain.

Translating night to day runs the night encoder then the day decoder; the cycle runs the day encoder and the
night decoder back. Encoder: 7x7 reflection-padded convolution, two stride-2 3x3 down-samplings and residual
blocks; decoder: residual blocks, two 4x4 stride-2 transposed convolutions and a 7x7 convolution with Tanh
(images in [-1, 1]). InstanceNorm as in the reference. Inputs must be multiples of 4 in height and width.
"""

from __future__ import annotations

import torch
from torch import nn

NIGHT, DAY = 0, 1


class ResnetBlock(nn.Module):
    """Two reflection-padded 3x3 convolutions with InstanceNorm and an identity shortcut."""

    def __init__(self, dim: int, use_dropout: bool = False) -> None:
        super().__init__()
        layers: list[nn.Module] = [
            nn.ReflectionPad2d(1),
            nn.Conv2d(dim, dim, 3),
            nn.InstanceNorm2d(dim),
            nn.ReLU(True),
        ]
        if use_dropout:
            layers.append(nn.Dropout(0.5))
        layers += [nn.ReflectionPad2d(1), nn.Conv2d(dim, dim, 3), nn.InstanceNorm2d(dim)]
        self.block = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.block(x)


class DomainEncoder(nn.Module):
    """Image -> latent at 1/4 resolution with ``4 * ngf`` channels."""

    def __init__(
        self, in_channels: int = 1, ngf: int = 64, n_blocks: int = 4, use_dropout: bool = False
    ) -> None:
        super().__init__()
        layers: list[nn.Module] = [
            nn.ReflectionPad2d(3),
            nn.Conv2d(in_channels, ngf, 7),
            nn.InstanceNorm2d(ngf),
            nn.ReLU(True),
        ]
        for i in range(2):
            mult = 2**i
            layers += [
                nn.Conv2d(ngf * mult, ngf * mult * 2, 3, stride=2, padding=1),
                nn.InstanceNorm2d(ngf * mult * 2),
                nn.ReLU(True),
            ]
        layers += [ResnetBlock(ngf * 4, use_dropout) for _ in range(n_blocks)]
        self.model = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.model(x)


class DomainDecoder(nn.Module):
    """Latent -> image of ``out_channels`` in [-1, 1]."""

    def __init__(
        self, out_channels: int = 1, ngf: int = 64, n_blocks: int = 5, use_dropout: bool = False
    ) -> None:
        super().__init__()
        layers: list[nn.Module] = [ResnetBlock(ngf * 4, use_dropout) for _ in range(n_blocks)]
        for i in range(2):
            mult = 2 ** (2 - i)
            layers += [
                nn.ConvTranspose2d(ngf * mult, ngf * mult // 2, 4, stride=2, padding=1),
                nn.InstanceNorm2d(ngf * mult // 2),
                nn.ReLU(True),
            ]
        layers += [nn.ReflectionPad2d(3), nn.Conv2d(ngf, out_channels, 7), nn.Tanh()]
        self.model = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.model(x)


class TwoDomainGenerator(nn.Module):
    """Encoders and decoders for the night (0) and day (1) domains.

    Args:
        channels: image channels of both domains.
        ngf: filters of the first layer.
        n_blocks: residual blocks in total, split ``n_blocks // 2`` to the encoder and the rest to the decoder
            (the reference's 9 gives 4 + 5).
    """

    def __init__(
        self, channels: int = 1, ngf: int = 64, n_blocks: int = 9, use_dropout: bool = False
    ) -> None:
        super().__init__()
        n_enc = n_blocks // 2
        self.encoders = nn.ModuleList([DomainEncoder(channels, ngf, n_enc, use_dropout) for _ in range(2)])
        self.decoders = nn.ModuleList(
            [DomainDecoder(channels, ngf, n_blocks - n_enc, use_dropout) for _ in range(2)]
        )

    def forward(self, x: torch.Tensor, in_domain: int = NIGHT, out_domain: int = DAY) -> torch.Tensor:
        return self.decoders[out_domain](self.encoders[in_domain](x))

    def domain_parameters(self, domain: int) -> list[nn.Parameter]:
        """Parameters of one domain's encoder and decoder (the reference optimises them together)."""
        return [*self.encoders[domain].parameters(), *self.decoders[domain].parameters()]
