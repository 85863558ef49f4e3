"""Nodes of the ``localization`` pipeline: wiring around ``night_pipeline.localization.study``.

Each node takes the narrow parameter blocks it reads (``params:localization.<block>``), so the
incremental runner re-runs only what a change touches; torch's thread count is set per node.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

import pandas as pd

from night_pipeline.localization import study
from night_pipeline.localization.settings import regressor_params, torch_threads
from night_pipeline.stages import require

if TYPE_CHECKING:
    from torch import nn


def select_pose_frames(
    frame_index: pd.DataFrame, mask_stats: pd.DataFrame, stage_plan: dict, params: dict
) -> pd.DataFrame:
    """The training and test frames with their role and masked fraction; left out without poses."""
    require(stage_plan, "pose_regression")
    return study.select_pose_frames(frame_index, mask_stats, params)


def train_pose_models_ut(
    pose_frames: pd.DataFrame,
    dynamic_masks: Mapping,
    channel_statistics: dict,
    regressor: dict,
    image_root: str,
) -> dict[str, Callable[[], nn.Module]]:
    """The UT regressors: trained on unmasked frames."""
    params = regressor_params(regressor, image_root)
    with torch_threads(regressor):
        return study.train_pose_models(pose_frames, dynamic_masks, channel_statistics, params, masked=False)


def train_pose_models_mt(
    pose_frames: pd.DataFrame,
    dynamic_masks: Mapping,
    channel_statistics: dict,
    regressor: dict,
    image_root: str,
) -> dict[str, Callable[[], nn.Module]]:
    """The MT regressors: trained on frames whose dynamic objects are zeroed after standardisation."""
    params = regressor_params(regressor, image_root)
    with torch_threads(regressor):
        return study.train_pose_models(pose_frames, dynamic_masks, channel_statistics, params, masked=True)


def predict_test_poses(
    pose_models_ut: Mapping,
    pose_models_mt: Mapping,
    pose_frames: pd.DataFrame,
    dynamic_masks: Mapping,
    channel_statistics: dict,
    regressor: dict,
    image_root: str,
) -> pd.DataFrame:
    """Poses of every test frame for the four combinations of every backbone."""
    params = regressor_params(regressor, image_root)
    with torch_threads(regressor):
        models = {"UT": pose_models_ut, "MT": pose_models_mt}
        return study.predict_test_poses(models, pose_frames, dynamic_masks, channel_statistics, params)


def predict_baseline_poses(pose_frames: pd.DataFrame, baselines: dict, image_root: str) -> pd.DataFrame:
    """The mean-pose and nearest-neighbour baselines for every test frame."""
    return study.predict_baseline_poses(pose_frames, {"baselines": baselines, "image_root": image_root})


def evaluate_poses(
    pose_predictions: pd.DataFrame,
    pose_baseline_predictions: pd.DataFrame,
    pose_frames: pd.DataFrame,
    params: dict,
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Per-frame errors, the study's table and the errors by masked fraction."""
    return study.evaluate_poses(pose_predictions, pose_baseline_predictions, pose_frames, params)


def plot_pose_errors(
    pose_errors: pd.DataFrame, pose_errors_by_masked_fraction: pd.DataFrame, params: dict
) -> dict:
    """CDFs, box plots and masked-fraction bars per test traversal."""
    return study.plot_pose_errors(pose_errors, pose_errors_by_masked_fraction, params)


def compute_saliency(
    pose_models_ut: Mapping,
    pose_models_mt: Mapping,
    pose_frames: pd.DataFrame,
    dynamic_masks: Mapping,
    channel_statistics: dict,
    regressor: dict,
    saliency: dict,
    image_root: str,
) -> tuple[dict, dict]:
    """Integrated Gradients + SmoothGrad maps of the UT and MT models, and their report."""
    params = regressor_params(regressor, image_root, saliency=saliency)
    with torch_threads(regressor):
        models = {"UT": pose_models_ut, "MT": pose_models_mt}
        return study.compute_saliency(models, pose_frames, dynamic_masks, channel_statistics, params)
