"""Learning-rate schedule of pix2pix: ``n_epochs`` at the base rate, then ``n_epochs_decay`` epochs decaying
linearly towards zero.

The reference steps its scheduler at the start of every epoch, so its last epoch trains at a rate of zero.
Here the factor is a function of the epoch being trained (0-based) and the scheduler steps after each epoch,
so epoch ``n_epochs + k`` (k = 0 .. n_epochs_decay - 1) trains at ``1 - (k + 1) / (n_epochs_decay + 1)``
of the
base rate: every epoch's rate is positive, the last one ``1 / (n_epochs_decay + 1)`` of it.
"""

from __future__ import annotations

import torch


def lr_factor(epoch: int, n_epochs: int, n_epochs_decay: int) -> float:
    """Multiplier of the base rate for 0-based ``epoch``."""
    if epoch < n_epochs:
        return 1.0
    return 1.0 - (epoch - n_epochs + 1) / float(n_epochs_decay + 1)


def epoch_rates(lr: float, n_epochs: int, n_epochs_decay: int) -> list[float]:
    """The rate each epoch trains at."""
    return [lr * lr_factor(e, n_epochs, n_epochs_decay) for e in range(n_epochs + n_epochs_decay)]


def make_scheduler(
    optimizer: torch.optim.Optimizer, n_epochs: int, n_epochs_decay: int
) -> torch.optim.lr_scheduler.LambdaLR:
    """LambdaLR whose rate after ``e`` calls of ``step()`` is the rate of epoch ``e``; call ``step()`` at the
    END of each epoch."""
    return torch.optim.lr_scheduler.LambdaLR(optimizer, lambda e: lr_factor(e, n_epochs, n_epochs_decay))
