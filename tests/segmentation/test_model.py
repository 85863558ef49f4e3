"""The Mask R-CNN builder: normalisation, anchors, sizes, and local pretrained weights."""

import pytest
import torch
from torch import nn
from torchvision.ops.misc import FrozenBatchNorm2d

from night_pipeline.segmentation.model import build_maskrcnn, rebuild


@pytest.mark.parametrize(
    ("norm", "layer"),
    [("group", nn.GroupNorm), ("batch", nn.BatchNorm2d), ("frozen_batch", FrozenBatchNorm2d)],
)
def test_norm_choice_reaches_the_backbone(norm, layer, tiny_model):
    model = build_maskrcnn(["a", "b"], **{**tiny_model, "norm": norm})
    assert isinstance(model.backbone.body.bn1, layer)
    assert model.roi_heads.box_predictor.cls_score.out_features == 3
    assert model.rpn.anchor_generator.sizes == ((8,), (16,), (32,), (64,), (128,))
    assert model.transform.min_size == (64,) and model.transform.max_size == 64


def test_trainable_layers_freeze_the_stem(tiny_model):
    model = build_maskrcnn(["a"], **{**tiny_model, "trainable_layers": 2})
    assert not model.backbone.body.conv1.weight.requires_grad
    assert not model.backbone.body.layer2[0].conv1.weight.requires_grad
    assert model.backbone.body.layer4[0].conv1.weight.requires_grad


def test_bad_arguments_name_the_parameter():
    with pytest.raises(ValueError, match="backbone must be one of"):
        build_maskrcnn(["a"], backbone="vgg")
    with pytest.raises(ValueError, match="norm must be one of"):
        build_maskrcnn(["a"], norm="layer")
    with pytest.raises(ValueError, match="one size per FPN level"):
        build_maskrcnn(["a"], anchor_sizes=[16, 32])


def test_pretrained_weights_replace_or_keep_predictors(tmp_path, tiny_model):
    torch.manual_seed(0)
    source = build_maskrcnn(["a", "b", "c"], **tiny_model)
    path = tmp_path / "ckpt.pth"
    torch.save(source.state_dict(), path)
    same = build_maskrcnn(["a", "b", "c"], **tiny_model, pretrained_weights=str(path))
    for key, value in source.state_dict().items():
        assert torch.equal(same.state_dict()[key], value), key
    other = build_maskrcnn(["x"], **tiny_model, pretrained_weights=str(path))
    assert torch.equal(other.backbone.body.conv1.weight, source.backbone.body.conv1.weight)
    assert other.roi_heads.box_predictor.cls_score.out_features == 2  # re-initialised for 1 class
    with pytest.raises(FileNotFoundError, match="pretrained_weights"):
        build_maskrcnn(["x"], **tiny_model, pretrained_weights=str(tmp_path / "none.pth"))


def test_rebuild_from_stored_config(tiny_model):
    model = build_maskrcnn(["a", "b"], **tiny_model)
    again = rebuild(model.night_pipeline_config)
    assert again.night_pipeline_config == model.night_pipeline_config
    assert set(again.state_dict()) == set(model.state_dict())
