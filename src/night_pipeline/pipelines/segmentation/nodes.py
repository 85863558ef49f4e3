"""Nodes of the ``segmentation`` pipeline: wiring around ``night_pipeline.segmentation.steps``.

Every model node takes the shared ``params:segmentation`` and its model's block
``params:segmentation.models.<name>``, so the pipeline can be instantiated once per model. The
training and the evaluation are left out (``StageSkipped``) when the stage plan says the drive
cannot feed them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pandas as pd

from night_pipeline.incremental import reads
from night_pipeline.segmentation import steps
from night_pipeline.stages import require

if TYPE_CHECKING:
    from torch import nn


def train_segmentation_model(
    frame_index: pd.DataFrame,
    annotations: dict,
    data_split: pd.DataFrame,
    stage_plan: dict,
    shared: dict,
    params: dict,
) -> nn.Module:
    """The model trained on the labelled train frames (or a COCO checkpoint used as it is)."""
    require(stage_plan, "segmentation")
    weights = (params.get("model") or {}).get("pretrained_weights")
    if weights:  # replaced in place, it re-runs this node (the incremental runner fingerprints it)
        reads.declare(weights)
    frames = steps.LabelledFrames(frame_index, annotations, data_split)
    return steps.train_segmentation_model(frames, shared, params)


def evaluate_segmentation_model(
    model: nn.Module,
    frame_index: pd.DataFrame,
    annotations: dict,
    data_split: pd.DataFrame,
    stage_plan: dict,
    shared: dict,
    params: dict,
) -> dict:
    """mAP, AP50, AP75 on the test split; left out when no test frame is labelled."""
    require(stage_plan, "segmentation_metrics")
    frames = steps.LabelledFrames(frame_index, annotations, data_split)
    return steps.evaluate_segmentation_model(model, frames, shared, params)


def predict_instances(
    model: nn.Module, frame_index: pd.DataFrame, shared: dict, params: dict
) -> pd.DataFrame:
    """The model's ``instances`` rows over every frame."""
    return steps.predict_instances(model, frame_index, shared, params)


def select_instances(annotations: dict, shared: dict, *predicted: pd.DataFrame) -> pd.DataFrame:
    """The ``instances`` table later pipelines read: every model's predictions, or the ground truth."""
    return steps.select_instances(annotations, shared, *predicted)


def collect_segmentation_metrics(shared: dict, *metrics: dict) -> dict:
    """Every model's metrics in one report."""
    return steps.collect_segmentation_metrics(shared, *metrics)
