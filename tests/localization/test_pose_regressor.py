import math

import pytest
import torch
import torchvision
from torch import nn

from night_pipeline.localization.regressor import build_pose_regressor


def test_head_shapes_and_initialisation():
    torch.manual_seed(0)
    model = build_pose_regressor("resnet18", in_channels=1, fc_units=2048)
    fc, bn, relu, drop = model.head
    assert (fc.in_features, fc.out_features) == (512, 2048)
    assert isinstance(bn, nn.BatchNorm1d) and bn.momentum == pytest.approx(0.01)
    assert isinstance(relu, nn.ReLU) and drop.p == pytest.approx(0.12)
    assert (model.out.in_features, model.out.out_features) == (2048, 7)
    # He (fan-in) initialisation: std = sqrt(2 / fan_in), zero biases
    assert float(fc.weight.detach().std()) == pytest.approx(math.sqrt(2 / 512), rel=0.05)
    assert float(model.out.weight.detach().std()) == pytest.approx(math.sqrt(2 / 2048), rel=0.05)
    assert float(fc.bias.detach().abs().max()) == 0.0 and float(model.out.bias.detach().abs().max()) == 0.0
    assert model.backbone.conv1.in_channels == 1
    model.eval()
    assert model(torch.randn(2, 1, 64, 64)).shape == (2, 7)


def test_output_affine_and_googlenet_without_aux():
    pose = [1.0, 2.0, 3.0, 1.0, 0.0, 0.0, 0.0]
    scale = [10.0, 10.0, 1.0, 0.1, 0.1, 0.1, 0.1]
    model = build_pose_regressor(
        "googlenet", in_channels=3, fc_units=64, output_offset=pose, output_scale=scale
    ).eval()
    assert model.backbone.aux1 is None and model.backbone.aux2 is None
    assert model.head[0].in_features == 1024
    x = torch.randn(2, 3, 64, 64)
    raw = model.out(model.head(model.backbone(x)))
    torch.testing.assert_close(model(x), torch.tensor(pose) + torch.tensor(scale) * raw)
    with torch.no_grad():
        model.out.weight.zero_()
    torch.testing.assert_close(model(x), torch.tensor(pose).expand(2, 7))  # zero output: the offset
    assert model.night_pipeline_config["kwargs"]["backbone"] == "googlenet"


def test_local_checkpoint_is_loaded(tmp_path):
    torch.manual_seed(1)
    reference = torchvision.models.resnet18(weights=None)
    path = tmp_path / "resnet18.pth"
    torch.save(reference.state_dict(), path)
    model = build_pose_regressor("resnet18", in_channels=3, fc_units=16, checkpoint=str(path))
    assert torch.equal(model.backbone.layer4[0].conv1.weight, reference.layer4[0].conv1.weight)
    gray = build_pose_regressor("resnet18", in_channels=1, fc_units=16, checkpoint=str(path))
    assert torch.allclose(gray.backbone.conv1.weight, reference.conv1.weight.sum(1, keepdim=True))
    with pytest.raises(FileNotFoundError):
        build_pose_regressor("resnet18", checkpoint=str(tmp_path / "absent.pth"))
    with pytest.raises(ValueError, match="backbone"):
        build_pose_regressor("vgg16")


def test_output_scale_keeps_the_initial_outputs():
    x = torch.randn(2, 1, 32, 32)
    torch.manual_seed(3)
    plain = build_pose_regressor("resnet18", in_channels=1, fc_units=32).eval()
    torch.manual_seed(3)
    scaled = build_pose_regressor(
        "resnet18", in_channels=1, fc_units=32, output_scale=[80.0, 40.0, 1.0, 0.1, 0.1, 0.1, 0.1]
    ).eval()
    torch.testing.assert_close(plain(x), scaled(x))
    with pytest.raises(ValueError, match="positive"):
        scaled.set_output_affine(scale=[0.0] * 7)
