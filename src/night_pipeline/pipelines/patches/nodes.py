"""Nodes of the ``patches`` pipeline: wiring around ``night_pipeline.patches.extract``."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from night_pipeline import protocols
from night_pipeline.patches import extract


def check_translation_sizes(params: dict, translation: dict) -> dict:
    """Before any work: the patch size suits every enabled translator (the message names the numbers)."""
    return extract.check_translation_sizes(params, translation)


def split_for_protocol(frame_index: pd.DataFrame, data_split: pd.DataFrame, protocol: dict) -> pd.DataFrame:
    """The frame split as the protocol assigns it (who fits, who is tested); left out, with the
    reason the stage plan gives too, where the drive lacks a traversal the protocol names."""
    return protocols.protocol_split(protocols.Protocol.from_params(protocol), frame_index, data_split)


def select_protocol_instances(instances: pd.DataFrame, annotations: dict, protocol: dict) -> pd.DataFrame:
    """The instances the protocol's test patches are cut around."""
    from night_pipeline.segmentation.steps import ground_truth_instances  # torch-free import at run time

    if protocols.Protocol.from_params(protocol).instances == "ground_truth":
        return ground_truth_instances(annotations)
    return instances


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
    protocol: dict | None = None,
    size_check: dict | None = None,
) -> tuple[dict[str, Callable[[], np.ndarray]], pd.DataFrame, dict]:
    """Aligned night/day patch pairs around every sign in a verified night frame (test patches
    thinned as the protocol says; ``None``: every one), and the report. ``size_check`` only
    orders this node after ``check_translation_sizes``."""
    del size_check
    conf = None if protocol is None else protocols.Protocol.from_params(protocol)
    pairs, index, report = extract.extract_patch_pairs(
        semantic_objects, frame_index, frame_pairs, params,
        one_split_per_object=conf is None or conf.split == "by_place",
    )
    return (pairs, index, report) if conf is None else protocols.thin_patch_set(pairs, index, report, conf)


def extract_control_patch_pairs(
    semantic_objects: pd.DataFrame,
    frame_index: pd.DataFrame,
    control_frame_pairs: pd.DataFrame,
    patches: pd.DataFrame,
    params: dict,
    protocol: dict,
) -> tuple[dict[str, Callable[[], np.ndarray]], pd.DataFrame]:
    """The protocol's test patches, each with the patch of the same sign in the control day drive."""
    conf = protocols.Protocol.from_params(protocol)
    test_frames = set(patches.loc[patches["split"] == "test", "night_frame_id"])
    pairs, index, _ = extract.extract_patch_pairs(
        semantic_objects[semantic_objects["frame_id"].isin(test_frames)], frame_index, control_frame_pairs,
        params, one_split_per_object=conf.split == "by_place",
    )
    return protocols.same_test_patches(pairs, index, patches)


def locate_street_lamps(
    semantic_objects: pd.DataFrame, frame_index: pd.DataFrame, raw_cameras: dict, params: dict
) -> pd.DataFrame:
    """Street-lamp detections, and per lamp a 3-D position triangulated where poses exist."""
    return extract.locate_street_lamps(semantic_objects, frame_index, raw_cameras, params)
