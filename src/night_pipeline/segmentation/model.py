"""Mask R-CNN builder: torchvision's ``MaskRCNN`` over a ResNet-FPN backbone, every choice an argument.

Training from scratch needs trainable normalisation: torchvision's ``resnet_fpn_backbone`` defaults to
frozen BatchNorm (fixed statistics of an ImageNet model), which does not learn without pretrained
weights. ``norm="group"`` (GroupNorm) learned fastest from scratch with small batches on CPU.
"""

from __future__ import annotations

import logging
from functools import partial
from pathlib import Path
from typing import Any

from torch import nn
from torchvision.models import resnet
from torchvision.models.detection import MaskRCNN
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.backbone_utils import BackboneWithFPN
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor
from torchvision.models.detection.mask_rcnn import MaskRCNNPredictor
from torchvision.ops import misc as misc_nn_ops

from night_pipeline import checks
from night_pipeline.checkpoints import CheckpointError, read_checkpoint
from night_pipeline.segmentation.roi_pooling import thread_roi_pooling

log = logging.getLogger(__name__)

BACKBONES = ("resnet18", "resnet34", "resnet50", "resnet101", "resnet152")
NORMS = ("group", "batch", "frozen_batch")
BUILDER = "night_pipeline.segmentation.model.build_maskrcnn"


def _norm_layer(norm: str, groups: int):
    if norm == "group":
        return lambda channels: nn.GroupNorm(min(groups, channels), channels)
    if norm == "batch":
        return nn.BatchNorm2d
    if norm == "frozen_batch":
        return misc_nn_ops.FrozenBatchNorm2d
    raise ValueError(f"segmentation model: norm must be one of {NORMS}, got {norm!r}")


# every setting of the project's Mask R-CNN and its default; the first block builds the network,
# the second is torchvision's ``MaskRCNN`` keyword arguments (its transform, RPN and box heads)
ARCHITECTURE_DEFAULTS: dict[str, Any] = {
    "backbone": "resnet18",
    "norm": "group",
    "norm_groups": 32,
    "trainable_layers": 5,
    "fpn_channels": 256,
    "anchor_sizes": [32, 64, 128, 256, 512],
    "aspect_ratios": [0.5, 1.0, 2.0],
    "representation_size": 1024,
    "mask_head_layers": 4,
    "mask_head_channels": 256,
}
MASKRCNN_DEFAULTS: dict[str, Any] = {
    "min_size": 512,
    "max_size": 640,
    "image_mean": [0.485, 0.456, 0.406],
    "image_std": [0.229, 0.224, 0.225],
    "rpn_batch_size_per_image": 256,
    "rpn_pre_nms_top_n_train": 2000,
    "rpn_post_nms_top_n_train": 2000,
    "rpn_pre_nms_top_n_test": 1000,
    "rpn_post_nms_top_n_test": 1000,
    "box_batch_size_per_image": 512,
    "box_detections_per_img": 100,
    "box_score_thresh": 0.05,
}


def build_maskrcnn(class_names: list[str], pretrained_weights: str | None = None, **kwargs: Any) -> MaskRCNN:
    """A ready (untrained or checkpoint-initialised) Mask R-CNN for ``class_names`` (background added).

    Args:
        class_names: the detector's classes, without background; index ``i`` is label ``i + 1``.
        pretrained_weights: local torchvision ``state_dict`` (or ``{"state_dict": ...}``) loaded with
            ``weights_only=True``; predictors whose shapes do not fit ``class_names`` are re-initialised.
        **kwargs: any key of :data:`ARCHITECTURE_DEFAULTS` or :data:`MASKRCNN_DEFAULTS` (as
            torchvision's builders take theirs). Among them: ``backbone``, a ResNet depth from
            ``BACKBONES``; ``norm``, ``group`` | ``batch`` (trainable) | ``frozen_batch`` (torchvision's
            default, for pretrained); ``anchor_sizes``, one size in pixels per FPN level (5 levels) at
            the model's internal size; ``aspect_ratios`` (height / width), shared by all levels;
            ``min_size``/``max_size``, the internal resize (800/1333 would upsample 640x512);
            ``box_score_thresh``, below which detections are dropped (the thesis used 0.6 for its output).
    """
    given = {k: v for k, v in kwargs.items() if v is not None}  # None (YAML null): the default
    merged = checks.with_defaults({**ARCHITECTURE_DEFAULTS, **MASKRCNN_DEFAULTS}, given, "segmentation model")
    arch = {k: merged[k] for k in ARCHITECTURE_DEFAULTS}
    options = {k: merged[k] for k in MASKRCNN_DEFAULTS}
    if arch["backbone"] not in BACKBONES:
        raise ValueError(f"segmentation model: backbone must be one of {BACKBONES}, got {arch['backbone']!r}")
    if not class_names:
        raise ValueError("segmentation model: class_names is empty")
    anchor_sizes = list(arch["anchor_sizes"])
    if len(anchor_sizes) != 5:
        raise ValueError(
            f"segmentation model: anchor_sizes needs one size per FPN level (5), got {anchor_sizes}"
        )
    ratios = tuple(float(r) for r in arch["aspect_ratios"])
    arch.update(anchor_sizes=anchor_sizes, aspect_ratios=list(ratios))
    norm, width = arch["norm"], int(arch["mask_head_channels"])
    body = getattr(resnet, arch["backbone"])(weights=None, norm_layer=_norm_layer(norm, arch["norm_groups"]))
    fpn = _fpn_backbone(body, int(arch["trainable_layers"]), int(arch["fpn_channels"]), norm)
    anchors = AnchorGenerator(tuple((int(s),) for s in anchor_sizes), (ratios,) * len(anchor_sizes))
    num_classes = len(class_names) + 1
    representation = int(arch["representation_size"])
    model = MaskRCNN(
        fpn,
        num_classes=None,
        rpn_anchor_generator=anchors,
        box_predictor=FastRCNNPredictor(representation, num_classes),
        box_head=_box_head(fpn.out_channels, representation),
        mask_head=_mask_head(fpn.out_channels, int(arch["mask_head_layers"]), width),
        mask_predictor=MaskRCNNPredictor(width, width, num_classes),
        **{k: (v if isinstance(v, list) else type(MASKRCNN_DEFAULTS[k])(v)) for k, v in options.items()},
    )
    thread_roi_pooling(model)
    if pretrained_weights:
        load_pretrained(model, pretrained_weights)
    model.night_pipeline_config = {
        "builder": BUILDER,
        # the normalisation is stored as given (None: the default), as before the settings had
        # defaults of their own, so that checkpoint fingerprints of earlier runs still match
        "kwargs": {
            "class_names": list(class_names),
            **arch,
            **options,
            "pretrained_weights": None,
            "image_mean": kwargs.get("image_mean"),
            "image_std": kwargs.get("image_std"),
        },
    }
    return model


def _fpn_backbone(body: nn.Module, trainable_layers: int, channels: int, norm: str) -> BackboneWithFPN:
    """ResNet body + FPN over layers 1-4 (+ max-pool level), as torchvision's, with a chosen width."""
    if not 0 <= trainable_layers <= 5:
        raise ValueError(f"segmentation model: trainable_layers must be 0..5, got {trainable_layers}")
    train = ["layer4", "layer3", "layer2", "layer1", "conv1"][:trainable_layers]
    if trainable_layers == 5:
        train.append("bn1")
    for name, parameter in body.named_parameters():
        if all(not name.startswith(layer) for layer in train):
            parameter.requires_grad_(False)
    widths = [body.inplanes // 8 * (2**i) for i in range(4)]
    groups = min(32, channels // 4) or 1
    return BackboneWithFPN(
        body,
        {f"layer{i + 1}": str(i) for i in range(4)},
        widths,
        channels,
        norm_layer=partial(nn.GroupNorm, groups) if norm == "group" else None,
    )


def _box_head(channels: int, representation_size: int) -> nn.Module:
    from torchvision.models.detection.faster_rcnn import TwoMLPHead

    return TwoMLPHead(channels * 7 * 7, representation_size)


def _mask_head(channels: int, layers: int, width: int) -> nn.Module:
    from torchvision.models.detection.mask_rcnn import MaskRCNNHeads

    return MaskRCNNHeads(channels, [width] * layers, 1)


# the parameter a model's weights come from; segmentation.steps puts the model's name in its place
PRETRAINED_PARAMETER = "segmentation.models.<model>.model.pretrained_weights"


def read_state_dict(path: str | Path) -> dict[str, Any]:
    """A local torchvision checkpoint's tensors (``weights_only=True``; a ``{"state_dict": ...}``
    wrapper is opened), or a :class:`~night_pipeline.checkpoints.CheckpointError` naming the file
    and the parameter (a missing file: ``MissingCheckpoint``, a ``FileNotFoundError``)."""
    state: Any = read_checkpoint(path, PRETRAINED_PARAMETER)
    state = state["state_dict"] if isinstance(state, dict) and "state_dict" in state else state
    if not isinstance(state, dict):
        raise CheckpointError(path, PRETRAINED_PARAMETER, f"holds a {type(state).__name__}, not a state_dict")
    return state


def load_pretrained(model: MaskRCNN, path: str | Path) -> None:
    """Load a local torchvision checkpoint (``weights_only=True``) into ``model``.

    Tensors whose shapes differ (the box and mask predictors of another class set) keep their fresh
    initialisation; when the configured classes are the checkpoint's own, the predictors are kept.
    """
    path = Path(path)
    state = read_state_dict(path)
    own = model.state_dict()
    kept = {k: v for k, v in state.items() if k in own and own[k].shape == v.shape}
    replaced = sorted(k for k, v in state.items() if k in own and own[k].shape != v.shape)
    missing = sorted(k for k in own if k not in state)
    if not kept:
        raise CheckpointError(
            path, PRETRAINED_PARAMETER, "has no tensor that fits the model (check backbone and norm)"
        )
    model.load_state_dict(kept, strict=False)
    log.info(
        "loaded %d tensors from %s; re-initialised %d (class-specific), %d not in checkpoint",
        len(kept),
        path,
        len(replaced),
        len(missing),
    )


COCO_BUILDER = "night_pipeline.segmentation.model.build_coco_maskrcnn"
# torchvision's COCO category ids (the 91-slot numbering its detection models predict) of the
# classes this project uses; COCO has no street lamp, and its one traffic sign is the stop sign
COCO_CATEGORY_IDS = {"person": 1, "bicycle": 2, "car": 3, "traffic_sign": 13}
COCO_VERSIONS = ("v1", "v2")
# the inference settings a COCO model takes, at torchvision's defaults
COCO_OPTIONS: dict[str, Any] = {
    "min_size": 800,
    "max_size": 1333,
    "box_score_thresh": 0.05,
    "box_detections_per_img": 100,
}


def build_coco_maskrcnn(
    class_names: list[str], pretrained_weights: str | None = None, version: str = "v1", **kwargs: Any
) -> MaskRCNN:
    """torchvision's COCO Mask R-CNN (ResNet-50 FPN, ``version`` v1 or v2) from a user's local
    checkpoint, for inference: its predictions are read as ``class_names`` through their COCO
    categories (:data:`COCO_CATEGORY_IDS`; other categories are dropped). Nothing is downloaded.

    ``model.night_pipeline_label_names[label - 1]`` is the class of a predicted label (``None``
    for a COCO category this project does not use), as ``class_names[label - 1]`` is for the
    project's own models. ``pretrained_weights`` must hold the whole model's
    ``state_dict`` (strictly: a checkpoint of another architecture fails naming the file).
    ``kwargs``: torchvision's inference settings of :data:`COCO_OPTIONS` (its defaults when absent).
    """
    from torchvision.models.detection import maskrcnn_resnet50_fpn, maskrcnn_resnet50_fpn_v2

    if version not in COCO_VERSIONS:
        raise ValueError(f"segmentation model: COCO version must be one of {COCO_VERSIONS}, got {version!r}")
    unknown = sorted(set(class_names) - set(COCO_CATEGORY_IDS))
    given = {k: v for k, v in kwargs.items() if v is not None}
    merged = checks.with_defaults(COCO_OPTIONS, given, "segmentation model (COCO)")
    options = {k: type(COCO_OPTIONS[k])(v) for k, v in merged.items()}
    builder = maskrcnn_resnet50_fpn if version == "v1" else maskrcnn_resnet50_fpn_v2
    model = thread_roi_pooling(builder(weights=None, weights_backbone=None, num_classes=91, **options))
    if pretrained_weights:
        path = Path(pretrained_weights)
        state = read_state_dict(path)
        try:
            model.load_state_dict(state)
        except RuntimeError as exc:
            raise CheckpointError(
                path,
                PRETRAINED_PARAMETER,
                f"is not a COCO checkpoint of torchvision's "
                f"maskrcnn_resnet50_fpn{'' if version == 'v1' else '_v2'}: {str(exc)[:300]}",
            ) from exc
    names: list[str | None] = [None] * 90
    for name in class_names:
        if name in COCO_CATEGORY_IDS:
            names[COCO_CATEGORY_IDS[name] - 1] = name
    model.night_pipeline_label_names = names
    if unknown:
        log.info("COCO checkpoint: no COCO category for %s; they are not predicted", unknown)
    model.night_pipeline_config = {
        "builder": COCO_BUILDER,
        "kwargs": {
            "class_names": list(class_names),
            "pretrained_weights": None,
            "version": version,
            **options,
        },
    }
    return model


def rebuild(config: dict) -> MaskRCNN:
    """Rebuild a model from its ``night_pipeline_config`` (as stored in the model artefact)."""
    if config.get("builder") != BUILDER:
        raise ValueError(f"segmentation model: unknown builder {config.get('builder')!r}")
    return build_maskrcnn(**config["kwargs"])
