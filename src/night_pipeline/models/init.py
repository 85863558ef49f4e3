"""Weight initialisation shared by the GAN models (pix2pix / CycleGAN 'normal' init)."""

from __future__ import annotations

from torch import nn


def init_weights(module: nn.Module, std: float = 0.02) -> nn.Module:
    """Initialise convolutions N(0, std) with zero bias and BatchNorm scales N(1, std) with zero shift.

    This is the ``init_type='normal'``, ``init_gain=0.02`` scheme of the pix2pix reference. Draws from the
    global torch generator, so seed it first for repeatable weights. Returns ``module`` for chaining.
    """

    def _init(m: nn.Module) -> None:
        if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d, nn.Linear)):
            nn.init.normal_(m.weight, 0.0, std)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
        elif isinstance(m, nn.BatchNorm2d):
            if m.weight is not None:
                nn.init.normal_(m.weight, 1.0, std)
            if m.bias is not None:
                nn.init.zeros_(m.bias)

    module.apply(_init)
    return module
