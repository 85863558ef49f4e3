"""Node of the ``night_localization`` pipeline: wiring around ``night_pipeline.localization.night``."""

from __future__ import annotations

from collections.abc import Mapping

import pandas as pd

from night_pipeline import protocols
from night_pipeline.localization import night as night_test
from night_pipeline.localization.night import AS_IS, DAY
from night_pipeline.localization.settings import regressor_params, torch_threads

__all__ = ["AS_IS", "DAY", "evaluate_night_localization"]


def evaluate_night_localization(
    pose_models_ut: Mapping,
    converted_frames: Mapping,
    frame_index: pd.DataFrame,
    channel_statistics: dict,
    regressor: dict,
    evaluation: dict,
    night: dict,
    image_root: str,
    protocol: dict | None = None,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The UT regressors tested on the night traversal's frames as they are, as each translation
    method converted them, and on the day test traversal's frames nearest (by true position) to
    those night frames, for reference. Returns the table (median/mean errors with bootstrap
    intervals and the share of frames within (0.25 m, 2 deg), (0.5 m, 5 deg), (5 m, 10 deg)) and
    the per-frame errors. Every row of a night traversal is on the same frames: those every
    method converted (``frame_set``; ``frames`` counts them), so the rows compare pairwise; a
    method's figures on all its own frames stand beside as ``own_*``, and the per-frame errors
    mark the common frames (``in_common_frames``). A protocol by traversal tests its test
    traversals."""
    if protocol is not None:
        night = protocols.night_settings(night, protocols.Protocol.from_params(protocol))
    params = regressor_params(
        regressor,
        image_root,
        night=night,
        bootstrap=evaluation.get("bootstrap", {}),
        thresholds=evaluation.get("thresholds"),
    )
    with torch_threads(regressor):
        return night_test.evaluate_night_localization(
            pose_models_ut, converted_frames, frame_index, channel_statistics, params
        )
