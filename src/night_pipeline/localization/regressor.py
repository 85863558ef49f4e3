"""The pose regressor of the masking study: a torchvision backbone and a 7-d regression head.

``build_pose_regressor`` takes every choice as an argument and returns a ready ``nn.Module``
whose output is ``[x, y, z, qw, qx, qy, qz]`` (the quaternion is not normalised by the model).

Backbones come from torchvision *without downloaded weights*; an optional local checkpoint
(a torchvision ``state_dict`` file) is loaded with ``torch.load(weights_only=True)``.
``googlenet`` is built with its auxiliary heads off; the study's ResNetV2-152 (pre-activation)
is not in torchvision, so ``resnet152`` (v1.5) stands in for it.

Head: ``Linear(features, 2048) -> BatchNorm1d(momentum=0.01) -> ReLU -> Dropout(0.12) ->
Linear(2048, 7)`` (TensorFlow's BatchNorm momentum 0.99 is PyTorch's 0.01: PyTorch weighs the
*new* batch, TensorFlow the running value). The new layers get He (Kaiming normal, fan-in)
initialisation with zero biases.

The 7-d output is ``offset + scale * Linear(h)`` with two fixed buffers (an affine
re-parametrisation of the last layer, not extra capacity): ``offset`` may be the mean training
pose, so the untrained regressor starts at the mean-pose baseline instead of the world origin, and
``scale`` the training poses' spread per output, so that Adam at lr 1e-4 moves positions by metres
rather than centimetres per step — without it a 600 m route needs thousands of steps before the
outputs even span it (defaults: offset 0, scale 1, the study's plain linear layer). Setting a scale
divides the last layer's He-initialised weights by it, so the untrained outputs are the same as
without the scale: only the step size of the optimiser changes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
import torchvision
from torch import nn

from night_pipeline import checks
from night_pipeline.checkpoints import CheckpointError, load_state, read_checkpoint

BACKBONES = ("googlenet", "resnet18", "resnet34", "resnet50", "resnet152")
BUILDER = "night_pipeline.localization.regressor.build_pose_regressor"


def _backbone(name: str) -> tuple[nn.Module, int]:
    """The torchvision trunk (classifier removed) and its feature width."""
    if name not in BACKBONES:
        raise ValueError(f"localization: backbone {name!r} is not one of {BACKBONES}")
    if name == "googlenet":
        net = torchvision.models.googlenet(
            weights=None, aux_logits=False, init_weights=True, transform_input=False
        )
    else:
        net = getattr(torchvision.models, name)(weights=None)
    return net, net.fc.in_features


def _load_checkpoint(net: nn.Module, path: str | Path, backbone: str) -> None:
    """The backbone's local torchvision weights, or a ``CheckpointError`` naming the file and
    ``localization.regressor.checkpoints.<backbone>``."""
    parameter = f"localization.regressor.checkpoints.{backbone}"
    state = read_checkpoint(path, parameter)
    if isinstance(state, dict) and "state_dict" in state and isinstance(state["state_dict"], dict):
        state = state["state_dict"]
    if not isinstance(state, dict):
        raise CheckpointError(path, parameter, f"holds a {type(state).__name__}, not a state_dict")
    state = {k: v for k, v in state.items() if not k.startswith(("fc.", "aux1.", "aux2."))}
    missing, unexpected = load_state(net, state, path, parameter, strict=False)
    missing = [k for k in missing if not k.startswith("fc.")]
    if missing or unexpected:
        raise CheckpointError(
            path,
            parameter,
            f"does not fit the {backbone} backbone "
            f"(missing {missing[:5]}, unexpected {list(unexpected)[:5]})",
        )


def _first_conv(net: nn.Module, name: str) -> tuple[nn.Module, str]:
    return (net.conv1, "conv") if name == "googlenet" else (net, "conv1")


def _adapt_input_channels(net: nn.Module, name: str, in_channels: int) -> None:
    """Replace the first convolution for ``in_channels`` inputs (grayscale frames: 1); trained
    RGB filters are summed over their input channels, so a gray image gives the response the
    RGB network gives to the same gray replicated."""
    if in_channels == 3:
        return
    owner, attr = _first_conv(net, name)
    old: nn.Conv2d = getattr(owner, attr)
    new = nn.Conv2d(
        in_channels, old.out_channels, old.kernel_size, old.stride, old.padding, bias=old.bias is not None
    )
    with torch.no_grad():
        summed = old.weight.sum(dim=1, keepdim=True)
        new.weight.copy_(summed.repeat(1, in_channels, 1, 1) / in_channels)
        if old.bias is not None:
            new.bias.copy_(old.bias)
    setattr(owner, attr, new)


class PoseRegressor(nn.Module):
    """Backbone features -> FC 2048 + BN + ReLU + dropout -> 7-d pose ``[x(3), q(4)]``."""

    def __init__(
        self,
        backbone: nn.Module,
        features: int,
        fc_units: int = 2048,
        dropout: float = 0.12,
        bn_momentum: float = 0.01,
    ):
        super().__init__()
        self.backbone = backbone
        self.head = nn.Sequential(
            nn.Linear(features, fc_units),
            nn.BatchNorm1d(fc_units, momentum=bn_momentum),
            nn.ReLU(inplace=True),
            nn.Dropout(dropout),
        )
        self.out = nn.Linear(fc_units, 7)
        for layer in (self.head[0], self.out):
            nn.init.kaiming_normal_(layer.weight, mode="fan_in", nonlinearity="relu")
            nn.init.zeros_(layer.bias)
        nn.init.ones_(self.head[1].weight)
        nn.init.zeros_(self.head[1].bias)
        self.register_buffer("output_offset", torch.zeros(7))
        self.register_buffer("output_scale", torch.ones(7))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.output_offset + self.output_scale * self.out(self.head(self.backbone(x)))

    def set_output_affine(self, offset: list[float] | None = None, scale: list[float] | None = None) -> None:
        """Fix the output's ``offset`` (e.g. the mean training pose) and ``scale`` (7 values each)."""
        with torch.no_grad():
            if offset is not None:
                self.output_offset.copy_(torch.as_tensor(offset, dtype=torch.float32))
            if scale is not None:
                new = torch.as_tensor(scale, dtype=torch.float32)
                if torch.any(new <= 0):
                    raise ValueError(f"output scale must be positive, got {new.tolist()}")
                # keep the initial outputs (He init in output units) what they were before scaling
                self.out.weight.mul_((self.output_scale / new)[:, None])
                self.out.bias.mul_(self.output_scale / new)
                self.output_scale.copy_(new)


# the head and input settings of the regressor, and their defaults (``localization.regressor.model``)
HEAD_DEFAULTS: dict[str, Any] = {
    "in_channels": 3,
    "fc_units": 2048,
    "dropout": 0.12,
    "bn_momentum": 0.01,
    "output_offset": None,  # the fixed output affine (see the module docstring)
    "output_scale": None,
}


def build_pose_regressor(
    backbone: str = "resnet18", checkpoint: str | None = None, **kwargs: Any
) -> PoseRegressor:
    """A ready pose regressor, as torchvision's builders: the backbone by name, its optional local
    torchvision weights (``checkpoint``, ``weights_only=True``), and any key of
    :data:`HEAD_DEFAULTS`. The model carries its config as ``night_pipeline_config``
    (``TorchModelDataset`` rebuilds it).
    """
    h = checks.with_defaults(HEAD_DEFAULTS, kwargs, "pose regressor")
    in_channels, fc_units, dropout, bn_momentum = (
        h["in_channels"],
        h["fc_units"],
        h["dropout"],
        h["bn_momentum"],
    )
    output_offset, output_scale = h["output_offset"], h["output_scale"]
    net, features = _backbone(backbone)
    if checkpoint:
        _load_checkpoint(net, checkpoint, backbone)
    _adapt_input_channels(net, backbone, int(in_channels))
    net.fc = nn.Identity()
    if backbone == "googlenet":
        net.dropout = nn.Identity()  # the head has its own dropout
    model = PoseRegressor(net, features, fc_units, dropout, bn_momentum)
    model.set_output_affine(output_offset, output_scale)
    model.night_pipeline_config = {
        "builder": BUILDER,
        "kwargs": {
            "backbone": backbone,
            "in_channels": int(in_channels),
            "fc_units": int(fc_units),
            "dropout": float(dropout),
            "bn_momentum": float(bn_momentum),
            "checkpoint": None,
            "output_offset": None if output_offset is None else [float(v) for v in output_offset],
            "output_scale": None if output_scale is None else [float(v) for v in output_scale],
        },
    }
    return model
