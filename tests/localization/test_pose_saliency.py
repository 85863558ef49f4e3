import numpy as np
import torch
from torch import nn

from night_pipeline.localization.saliency import PoseScalar, SaliencyConfig, attribute


class Tiny(nn.Module):
    def __init__(self):
        super().__init__()
        self.conv = nn.Conv2d(1, 4, 3, padding=1)
        self.fc = nn.Linear(4 * 4 * 4, 7)
        self.drop = nn.Dropout(0.5)

    def forward(self, x):
        h = torch.tanh(self.conv(x))
        h = nn.functional.adaptive_avg_pool2d(h, 4).flatten(1)
        return self.fc(self.drop(h)) + torch.tensor([5.0, 0, 0, 1, 0, 0, 0])


def test_saliency_map_shape_and_convergence():
    torch.manual_seed(0)
    model = Tiny()
    image = torch.randn(1, 16, 20)
    truth = np.array([7.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    black = np.array([-2.0])
    for target in ("position", "rotation"):
        scalar = PoseScalar(model, target, truth, np.zeros(3))
        res = attribute(
            scalar, image, black, SaliencyConfig(n_steps=40, nt_samples=3, internal_batch_size=16)
        )
        assert res.attributions.shape == (1, 16, 20) and res.saliency.shape == (16, 20)
        assert np.all(res.saliency >= 0) and res.saliency.sum() > 0
        assert res.delta_relative < 0.05, (target, res.delta_relative)
    assert not model.training  # explained in eval mode: dropout off


def test_pose_scalars():
    model = Tiny().eval()
    x = torch.randn(2, 1, 16, 20)
    truth = torch.tensor([3.0, 4.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    pos = PoseScalar(model, "position", truth, torch.zeros(3))(x)
    out = model(x)
    torch.testing.assert_close(pos, out[:, 0] * 0.6 + out[:, 1] * 0.8)
    rot = PoseScalar(model, "rotation", truth, torch.zeros(3))(x)
    torch.testing.assert_close(rot, out[:, 3] / out[:, 3:].norm(dim=1))
