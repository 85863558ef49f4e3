import math

import numpy as np
import pytest
import torch

from night_pipeline.localization.errors import rotation_error_deg
from night_pipeline.localization.loss import HomoscedasticPoseLoss, rotation_loss


def test_loss_matches_hand_computation():
    pred = torch.tensor([[1.0, 2.0, 2.0, 0.0, 0.0, 0.0, 2.0]])  # q_hat normalises to (0, 0, 0, 1)
    target = torch.tensor([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]])
    loss_fn = HomoscedasticPoseLoss(0.6, 0.2)
    total, parts = loss_fn(pred, target)
    lx, lq = 3.0, math.sqrt(2.0)  # ||(1,2,2)|| = 3; ||(1,0,0,-1)|| = sqrt 2 (same for -q)
    expected = lx * math.exp(-0.6) + 0.6 + lq * math.exp(-0.2) + 0.2
    assert parts["lx"] == pytest.approx(lx)
    assert parts["lq"] == pytest.approx(lq)
    assert float(total.detach()) == pytest.approx(expected, rel=1e-6)


def test_gradient_reaches_learned_weights():
    loss_fn = HomoscedasticPoseLoss()
    pred = torch.randn(4, 7, requires_grad=True)
    target = torch.randn(4, 7)
    total, _ = loss_fn(pred, target)
    total.backward()
    lx = float(torch.linalg.vector_norm(pred[:, :3] - target[:, :3], dim=1).mean().detach())
    # dL/ds_x = 1 - Lx exp(-s_x)
    assert float(loss_fn.s_x.grad) == pytest.approx(1 - lx * math.exp(-0.6), rel=1e-5)
    assert loss_fn.s_q.grad is not None and float(loss_fn.s_q.grad) != 0.0
    assert pred.grad is not None and torch.isfinite(pred.grad).all()


def test_q_and_minus_q_are_one_rotation():
    q = torch.tensor([[0.0, 0.0, 0.0, 0.9, 0.1, -0.3, 0.2]])
    target = torch.cat([torch.zeros(1, 3), torch.nn.functional.normalize(q[:, 3:], dim=1)], 1)
    flipped = q.clone()
    flipped[:, 3:] *= -1
    assert float(rotation_loss(q, target)) == pytest.approx(0.0, abs=1e-6)
    assert float(rotation_loss(flipped, target)) == pytest.approx(0.0, abs=1e-6)
    a = np.array([[0.9, 0.1, -0.3, 0.2]])
    b = np.array([[0.7, 0.3, 0.1, -0.2]])
    assert rotation_error_deg(a, b)[0] == pytest.approx(rotation_error_deg(-a, b)[0])
    assert rotation_error_deg(a, -a)[0] == pytest.approx(0.0, abs=1e-5)
