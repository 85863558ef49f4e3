"""The learned homoscedastic pose loss (Kendall & Cipolla 2017), as the masking study trains with.

``L = Lx * exp(-s_x) + s_x + Lq * exp(-s_q) + s_q`` with ``Lx = ||x - x_hat||_2`` and
``Lq = ||q - q_hat / ||q_hat|| ||_2``; ``s_x`` and ``s_q`` are learned (initialised to 0.6 and 0.2).
``q`` and ``-q`` are the same rotation, so ``Lq`` is the smaller of the distances to ``q`` and to
``-q``: a prediction is never pushed across the hemisphere for a sign convention.
"""

from __future__ import annotations

import torch
from torch import nn


def position_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean over the batch of ``||x - x_hat||_2`` (inputs ``(N, 7)`` or ``(N, 3)``)."""
    return torch.linalg.vector_norm(pred[:, :3] - target[:, :3], dim=1).mean()


def rotation_loss(pred: torch.Tensor, target: torch.Tensor, eps: float = 1e-8) -> torch.Tensor:
    """Mean over the batch of ``min(||q - q_hat/||q_hat|| ||, ||q + q_hat/||q_hat|| ||)``."""
    q_hat = pred[:, -4:]
    q_hat = q_hat / torch.linalg.vector_norm(q_hat, dim=1, keepdim=True).clamp_min(eps)
    q = target[:, -4:]
    plus = torch.linalg.vector_norm(q - q_hat, dim=1)
    minus = torch.linalg.vector_norm(q + q_hat, dim=1)
    return torch.minimum(plus, minus).mean()


class HomoscedasticPoseLoss(nn.Module):
    """``Lx exp(-s_x) + s_x + Lq exp(-s_q) + s_q`` with learned ``s_x``, ``s_q``."""

    def __init__(self, s_x: float = 0.6, s_q: float = 0.2):
        super().__init__()
        self.s_x = nn.Parameter(torch.tensor(float(s_x)))
        self.s_q = nn.Parameter(torch.tensor(float(s_q)))

    def forward(self, pred: torch.Tensor, target: torch.Tensor) -> tuple[torch.Tensor, dict[str, float]]:
        lx = position_loss(pred, target)
        lq = rotation_loss(pred, target)
        total = lx * torch.exp(-self.s_x) + self.s_x + lq * torch.exp(-self.s_q) + self.s_q
        return total, {
            "loss": float(total.detach()),
            "lx": float(lx.detach()),
            "lq": float(lq.detach()),
            "s_x": float(self.s_x.detach()),
            "s_q": float(self.s_q.detach()),
        }
