"""Nodes of the ``translation`` pipeline: wiring around ``night_pipeline.translation.fitting``.
The methods (torch) are imported inside those functions: registering the pipelines imports no
torch."""

from __future__ import annotations

from typing import TYPE_CHECKING

import pandas as pd

from night_pipeline.translation import fitting

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from night_pipeline.translation.base import Translator


def fit_translators(
    patches: pd.DataFrame | None,
    patch_pairs: dict,
    frame_pairs: pd.DataFrame,
    frame_index: pd.DataFrame,
    data_split: pd.DataFrame,
    params: dict,
) -> tuple[dict[str, Translator], dict[str, pd.DataFrame]]:
    """Every enabled method fitted on the data it declares; the per-epoch loss tables."""
    return fitting.fit_translators(patches, patch_pairs, frame_pairs, frame_index, data_split, params)


def convert_test_set(  # noqa: PLR0913  (the methods, the patches and frames they convert, settings)
    translators: dict[str, Translator],
    patches: pd.DataFrame | None,
    patch_pairs: dict,
    frame_pairs: pd.DataFrame,
    frame_index: pd.DataFrame,
    data_split: pd.DataFrame,
    params: dict,
) -> tuple[dict, dict]:
    """The test patches and the night test frames converted by every fitted method."""
    return fitting.convert_test_set(
        translators, patches, patch_pairs, frame_pairs, frame_index, data_split, params
    )


def plot_translation_losses(translation_losses: dict) -> Figure:
    """Per-epoch losses of every trained method."""
    return fitting.plot_translation_losses(translation_losses)
