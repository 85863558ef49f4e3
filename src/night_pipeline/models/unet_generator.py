"""U-Net generator of pix2pix (Isola et al. 2017) whose depth follows the input size.

Each level halves the resolution with a 4x4 stride-2 convolution and doubles it back with a 4x4 stride-2
transposed convolution; the skip connection concatenates a level's input with its decoder output. Widths are
``ngf * min(2**level, 8)``, BatchNorm everywhere except the outermost down-convolution and the innermost
encoder, LeakyReLU(0.2) down, ReLU up, Tanh out (images in [-1, 1]).

A U-Net of depth ``d`` needs heights and widths that are multiples of ``2**d``; :func:`check_unet_input_size`
says so, naming the numbers, before any training starts. For a 128-px patch the depth is 7 (the reference's
``unet_128``), for 256 px it is 8 (``unet_256``).

Dropout(0.5) sits in the inner blocks as in the reference: the non-innermost blocks whose input and output
widths are both ``8 * ngf`` (``depth - 5`` of them: 2 for 128 px). Shallower nets (``depth <= 5``, tiny test
sizes) would have none, so there the block just above the innermost gets it.
"""

from __future__ import annotations

import math

import torch
from torch import nn


def check_unet_input_size(height: int, width: int, depth: int) -> None:
    """Raise ``ValueError`` naming the sizes when a U-Net of ``depth`` cannot take ``height`` x ``width``."""
    if depth < 1:
        raise ValueError(f"U-Net depth must be at least 1, got {depth}")
    step = 2**depth
    bad = [
        f"{name} {value}"
        for name, value in (("height", height), ("width", width))
        if value % step or value < step
    ]
    if bad:
        raise ValueError(
            f"A U-Net generator of depth {depth} ({depth} down-samplings) takes heights and widths that are "
            f"multiples of 2^{depth} = {step}; got {height}x{width} (height x width), and "
            f"{' and '.join(bad)} {'is' if len(bad) == 1 else 'are'} not. Choose a size such as "
            f"{step}, {2 * step} or {3 * step}, or a smaller depth."
        )


def unet_depth_for(height: int, width: int, max_depth: int | None = None, min_depth: int = 3) -> int:
    """Depth of the U-Net for an input size: the most down-samplings both sides allow (7 for 128x128).

    That is the largest ``d`` with ``2**d`` dividing both sides and not exceeding the shorter one, capped at
    ``max_depth``. Raises ``ValueError`` naming the size when it is below ``min_depth``.
    """
    depth = 0
    while (
        height % 2 ** (depth + 1) == 0
        and width % 2 ** (depth + 1) == 0
        and 2 ** (depth + 1) <= min(height, width)
    ):
        depth += 1
    if max_depth is not None:
        depth = min(depth, max_depth)
    if depth < min_depth:
        raise ValueError(
            f"Input size {height}x{width} (height x width) allows only {depth} U-Net down-samplings "
            f"(sides must "
            f"be multiples of 2^d); at least {min_depth} are needed, e.g. multiples of {2**min_depth}."
        )
    return depth


class LayoutIndependentDropout(nn.Module):
    """Dropout whose random mask is drawn in NCHW order whatever the tensor's memory layout.

    ``nn.Dropout`` draws its mask in memory order, so a channels-last tensor gets a different mask from the
    same seed. This one draws exactly what ``nn.Dropout`` draws on a contiguous tensor (same generator calls,
    same values), so channels-last training stays the same computation as the reference.
    """

    def __init__(self, p: float = 0.5) -> None:
        super().__init__()
        self.p = p

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training or self.p == 0.0:
            return x
        noise = torch.empty(x.shape, dtype=x.dtype, device=x.device).bernoulli_(1.0 - self.p)
        return x * noise.div_(1.0 - self.p)

    def extra_repr(self) -> str:
        return f"p={self.p}"


class UnetSkipBlock(nn.Module):
    """One U-Net level: down-sample, the inner levels (``submodule``; none: the innermost level),
    up-sample, concatenate the input. ``channels``: ``(outer, inner)`` filters; the outermost level
    takes ``input_nc`` channels (the image's) and returns ``outer`` without concatenating."""

    def __init__(
        self,
        channels: tuple[int, int],
        submodule: nn.Module | None = None,
        outermost: bool = False,
        input_nc: int | None = None,
        use_dropout: bool = False,
    ) -> None:
        super().__init__()
        outer_nc, inner_nc = channels
        innermost = submodule is None
        self.outermost = outermost
        input_nc = outer_nc if input_nc is None else input_nc
        downconv = nn.Conv2d(input_nc, inner_nc, kernel_size=4, stride=2, padding=1, bias=False)
        if outermost:
            upconv = nn.ConvTranspose2d(inner_nc * 2, outer_nc, kernel_size=4, stride=2, padding=1)
            layers: list[nn.Module] = [downconv, submodule, nn.ReLU(True), upconv, nn.Tanh()]
        elif innermost:
            upconv = nn.ConvTranspose2d(inner_nc, outer_nc, kernel_size=4, stride=2, padding=1, bias=False)
            layers = [nn.LeakyReLU(0.2, True), downconv, nn.ReLU(True), upconv, nn.BatchNorm2d(outer_nc)]
        else:
            upconv = nn.ConvTranspose2d(
                inner_nc * 2, outer_nc, kernel_size=4, stride=2, padding=1, bias=False
            )
            layers = [
                nn.LeakyReLU(0.2, True),
                downconv,
                nn.BatchNorm2d(inner_nc),
                submodule,
                nn.ReLU(True),
                upconv,
                nn.BatchNorm2d(outer_nc),
            ]
            if use_dropout:
                layers.append(LayoutIndependentDropout(0.5))
        self.model = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.outermost:
            return self.model(x)
        return torch.cat([x, self.model(x)], 1)


class UnetGenerator(nn.Module):
    """pix2pix U-Net generator.

    Args:
        in_channels: channels of the input image (1 for grayscale frames, 3 for RGB).
        out_channels: channels of the output image.
        depth: number of down-samplings; inputs must be multiples of ``2**depth`` (see
            :func:`unet_depth_for`, 7 for 128 px).
        ngf: filters of the outermost level.
        use_dropout: Dropout(0.5) in the inner blocks (see the module docstring).
    """

    def __init__(
        self,
        in_channels: int = 1,
        out_channels: int = 1,
        depth: int = 7,
        ngf: int = 64,
        use_dropout: bool = True,
    ) -> None:
        super().__init__()
        if depth < 2:
            raise ValueError(f"UnetGenerator needs depth >= 2, got {depth}")
        self.in_channels, self.out_channels, self.depth, self.ngf = in_channels, out_channels, depth, ngf
        width = [ngf * min(2**level, 8) for level in range(depth)]
        dropout_levels = {lv for lv in range(1, depth - 1) if width[lv] == width[lv - 1] == 8 * ngf}
        if use_dropout and not dropout_levels and depth >= 3:
            dropout_levels = {depth - 2}
        self.dropout_levels = sorted(dropout_levels) if use_dropout else []
        block = UnetSkipBlock((width[depth - 2], width[depth - 1]))
        for level in range(depth - 2, 0, -1):
            block = UnetSkipBlock(
                (width[level - 1], width[level]), block, use_dropout=use_dropout and level in dropout_levels
            )
        self.model = UnetSkipBlock((out_channels, width[0]), block, outermost=True, input_nc=in_channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.model(x)

    @staticmethod
    def depth_for(size: int) -> int:
        """Depth for a square power-of-two size (``log2(size)``)."""
        return int(math.log2(size))
