"""Nodes of the ``masking`` pipeline: wiring around ``night_pipeline.masking.steps``."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from night_pipeline.masking import steps


def build_dynamic_masks(
    frame_index: pd.DataFrame, instances: pd.DataFrame, params: dict
) -> tuple[dict[str, Callable[[], np.ndarray]], pd.DataFrame]:
    """One mask per frame of the dynamic classes, and the masked fraction per frame and class."""
    return steps.build_dynamic_masks(frame_index, instances, params)


def compute_masking_metrics(
    mask_stats: pd.DataFrame,
    instances: pd.DataFrame,
    annotations: dict,
    frame_index: pd.DataFrame,
    params: dict,
) -> dict:
    """Masked fractions in the study's bins, and the IoU of predicted against true dynamic masks."""
    return steps.compute_masking_metrics(mask_stats, instances, annotations, frame_index, params)


def compute_channel_statistics(frame_index: pd.DataFrame, params: dict) -> dict:
    """Per-channel mean and standard deviation over the frames (streamed)."""
    return steps.compute_channel_statistics(frame_index, params)
