"""Nodes of the ``evaluation`` pipeline: wiring around ``night_pipeline.evaluation`` (the
counting and tables in ``scoring``, the figures in ``figures``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from night_pipeline.evaluation import figures, scoring

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure


def score_patches(
    converted_patches: dict, patch_pairs: dict, patches: pd.DataFrame, params: dict
) -> pd.DataFrame:
    """Per test patch and method: ORB counts against the true day patch and the chance floor."""
    return scoring.score_patches(converted_patches, patch_pairs, patches, params)


def summarise_patch_scores(patch_scores: pd.DataFrame, params: dict) -> tuple[pd.DataFrame, str, dict]:
    """The matching table, its Markdown form and the verdict."""
    return scoring.summarise_patch_scores(patch_scores, params)


def score_frames(
    converted_frames: dict, frame_pairs: pd.DataFrame, frame_index: pd.DataFrame, params: dict
) -> pd.DataFrame:
    """Per night test frame and method: counts and image quality against the warped day frame."""
    return scoring.score_frames(converted_frames, frame_pairs, frame_index, params)


def summarise_frame_scores(frame_scores: pd.DataFrame, params: dict) -> pd.DataFrame:
    """A row per method with intervals over test frames."""
    return scoring.summarise_frame_scores(frame_scores, params)


def plot_patch_grid(
    patch_scores: pd.DataFrame, converted_patches: dict, patch_pairs: dict, params: dict
) -> Figure:
    return figures.plot_patch_grid(patch_scores, converted_patches, patch_pairs, params)


def plot_verified_counts(matching_table: pd.DataFrame) -> Figure:
    return figures.plot_verified_counts(matching_table)


def plot_example_matches(
    patch_scores: pd.DataFrame, converted_patches: dict, patch_pairs: dict, params: dict
) -> Figure:
    return figures.plot_example_matches(patch_scores, converted_patches, patch_pairs, params)
