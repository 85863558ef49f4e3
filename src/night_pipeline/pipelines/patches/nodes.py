"""Nodes of the ``patches`` pipeline: wiring around ``night_pipeline.patches.extract``."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from night_pipeline.patches import extract


def check_translation_sizes(params: dict, translation: dict) -> dict:
    """Before any work: the patch size suits every enabled translator (the message names the numbers)."""
    return extract.check_translation_sizes(params, translation)


def collect_semantic_objects(
    frame_index: pd.DataFrame,
    annotations: dict,
    instances: pd.DataFrame,
    data_split: pd.DataFrame,
    params: dict,
) -> pd.DataFrame:
    """The static semantic objects with a stable identity (labelled on training frames, detected on test)."""
    return extract.collect_semantic_objects(frame_index, annotations, instances, data_split, params)


def extract_patch_pairs(
    semantic_objects: pd.DataFrame,
    frame_index: pd.DataFrame,
    frame_pairs: pd.DataFrame,
    params: dict,
    size_check: dict | None = None,
) -> tuple[dict[str, Callable[[], np.ndarray]], pd.DataFrame, dict]:
    """Aligned night/day patch pairs around every sign in a verified night frame, and the report."""
    return extract.extract_patch_pairs(semantic_objects, frame_index, frame_pairs, params, size_check)


def locate_street_lamps(
    semantic_objects: pd.DataFrame, frame_index: pd.DataFrame, raw_cameras: dict, params: dict
) -> pd.DataFrame:
    """Street-lamp detections, and per lamp a 3-D position triangulated where poses exist."""
    return extract.locate_street_lamps(semantic_objects, frame_index, raw_cameras, params)
