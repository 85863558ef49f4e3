"""Nodes of the ``translation`` pipeline: wiring around ``night_pipeline.translation.fitting``.
The methods (torch) are imported inside those functions: registering the pipelines imports no
torch."""

from __future__ import annotations

from typing import TYPE_CHECKING

import pandas as pd

from night_pipeline import protocols
from night_pipeline.translation import fitting

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from night_pipeline.translation.base import Translator


def _settings(params: dict, protocol: dict | None) -> dict:
    if protocol is None:
        return params
    return protocols.translation_settings(params, protocols.Protocol.from_params(protocol))


def fit_translators(
    patches: pd.DataFrame | None,
    patch_pairs: dict,
    frame_pairs: pd.DataFrame,
    frame_index: pd.DataFrame,
    protocol_split: pd.DataFrame,
    params: dict,
    protocol: dict | None = None,
) -> tuple[dict[str, Translator], dict[str, pd.DataFrame]]:
    """Every enabled method fitted on the data it declares (the protocol's training side, with the
    protocol's settings); the per-epoch loss tables."""
    run = fitting.TranslationData(patches, patch_pairs, frame_pairs, frame_index, protocol_split)
    return fitting.fit_translators(run, _settings(params, protocol))


def convert_test_set(
    translators: dict[str, Translator],
    patches: pd.DataFrame | None,
    patch_pairs: dict,
    frame_pairs: pd.DataFrame,
    frame_index: pd.DataFrame,
    protocol_split: pd.DataFrame,
    params: dict,
    protocol: dict | None = None,
    queries: dict | None = None,
) -> tuple[dict, dict]:
    """The protocol's test patches and night test frames converted by every fitted method; the
    frame methods also convert every night frame map_localization queries (``queries``: its
    ``map_localization.run.queries``, whose ``stride`` and ``split`` pick them)."""
    run = fitting.TranslationData(patches, patch_pairs, frame_pairs, frame_index, protocol_split)
    return fitting.convert_test_set(translators, run, _settings(params, protocol), queries)


def plot_translation_losses(translation_losses: dict) -> Figure:
    """Per-epoch losses of every trained method."""
    return fitting.plot_translation_losses(translation_losses)
