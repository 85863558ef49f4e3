"""Nodes of the ``evaluation`` pipeline: wiring around ``night_pipeline.evaluation`` (the
counting and tables in ``scoring``, the figures in ``figures``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from night_pipeline import protocols
from night_pipeline.evaluation import figures, scoring

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure


def score_patches(
    converted_patches: dict, patch_pairs: dict, patches: pd.DataFrame, params: dict
) -> pd.DataFrame:
    """Per test patch and method: ORB counts against the true day patch and the chance floor."""
    return scoring.score_patches(converted_patches, patch_pairs, patches, params)


def score_patches_against_control_day(
    converted_patches: dict, control_patch_pairs: dict, control_patches: pd.DataFrame, params: dict
) -> pd.DataFrame:
    """:func:`score_patches` against the control day drive's patches of the same test signs."""
    from night_pipeline.stages import StageSkipped

    signs = control_patches["object_id"].nunique()
    if signs < 2:  # the chance floor is another sign's day patch
        raise StageSkipped("control day target", f"{signs} test sign(s) with a control day patch, not 2")
    return scoring.score_patches(converted_patches, control_patch_pairs, control_patches, params)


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


def stack_protocol_tables(**tables: pd.DataFrame | None) -> pd.DataFrame:
    """Every protocol's table as one, with a ``protocol`` column (absent protocols left out)."""
    return protocols.stack(tables)


def collect_verdicts(**verdicts: dict | None) -> dict:
    """``{protocol: verdict}`` of the protocols that ran."""
    return protocols.collect(verdicts)


def join_day_targets(
    matching_table: pd.DataFrame, matching_verdict: dict, control_table: pd.DataFrame | None,
    control_verdict: dict | None,
) -> tuple[pd.DataFrame, dict]:
    """Both day targets' matching tables as one (``target`` column), the verdicts side by side."""
    return protocols.join_day_targets(matching_table, matching_verdict, control_table, control_verdict)
