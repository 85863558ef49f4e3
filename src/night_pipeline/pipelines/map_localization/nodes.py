"""Nodes of the ``map_localization`` pipeline."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import pandas as pd

from night_pipeline.formats.benchmark_layout import submission_name
from night_pipeline.formats.poses_file import submission_files
from night_pipeline.mapping.evaluate import cumulative_error_figure, per_frame_errors, summarise_localization
from night_pipeline.mapping.localize import POSE, RETRIEVALS, localize_queries
from night_pipeline.mapping.queries import QuerySources, build_queries, map_gps_positions, plan_queries
from night_pipeline.mapping.sfm_map import SfMMap

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def localize_on_map(
    sfm_maps: Mapping[str, SfMMap],
    frame_index: pd.DataFrame,
    data_split: pd.DataFrame,
    converted_frames: Mapping,
    converted_patches: Mapping | None,
    patches: pd.DataFrame | None,
    params: dict,
    raw_cameras: dict | None = None,
) -> pd.DataFrame:
    """The day control and every night test frame, as it is, with each feature-level baseline and
    as each translation method (and composite) converted it, localized against each day map (one
    per feature configuration, queries with the map's configuration); one row per frame, map,
    input and retrieval, with its errors. Each query is localized in its frame's own camera from
    ``raw_cameras`` (cameras.json, or a benchmark's query list: any COLMAP model); without them,
    in each map's camera. Without patches (a drive without instance labels) the composites are
    left out and every other input runs."""
    with_patches = patches is not None
    frames, inputs = plan_queries(
        frame_index,
        data_split,
        converted_frames,
        sfm_maps,
        with_patches=with_patches,
        cameras=raw_cameras,
        **params["queries"],
    )
    sources = QuerySources(params["raw_root"], converted_frames, converted_patches, patches, raw_cameras)
    queries = build_queries(frames, inputs, sources)
    map_gps = map_gps_positions(frame_index, sfm_maps, params["localize"].get("retrievals", RETRIEVALS))
    records = localize_queries(queries, sfm_maps, total=len(inputs), map_gps=map_gps, **params["localize"])
    return per_frame_errors(records, frames)


def map_localization_poses(
    map_localization_errors: pd.DataFrame, frame_index: pd.DataFrame | None = None, params: dict | None = None
) -> dict[str, str]:
    """The benchmark's submission files (world → camera) of every map, input and retrieval
    (:func:`~night_pipeline.formats.poses_file.submission_files` per map's configuration): keyed
    ``<features>/<input>/<retrieval>/poses`` with the localized queries only, and
    ``.../poses_with_fallback`` with every query, a failed one at hloc's fallback pose (its top
    retrieved map frame's), as hloc's ``localize_sfm`` writes its results for the benchmarks.
    Queries are named by frame id, or with ``params["names"]`` a benchmark layout's name (e.g.
    ``aachen_v1_1``) as that benchmark's server names them, from their paths in ``frame_index``."""
    pred, fallback = [f"pred_{c}" for c in POSE], [f"fallback_{c}" for c in POSE]
    errors = map_localization_errors
    layout = (params or {}).get("names")
    if layout is not None:
        paths = frame_index.set_index("frame_id")["path"]
        errors = errors.assign(frame_id=[submission_name(layout, paths[f]) for f in errors["frame_id"]])
    filled = errors.copy()
    if set(fallback) <= set(errors.columns):
        failed = errors[pred].isna().any(axis=1).to_numpy()
        filled.loc[failed, pred] = errors.loc[failed, fallback].to_numpy()
    files = {}
    for features, g in errors.groupby("features", sort=True):
        files.update({f"{features}/{key}": text for key, text in submission_files(g).items()})
        with_fallback = submission_files(filled.loc[g.index])
        files.update({f"{features}/{key}_with_fallback": text for key, text in with_fallback.items()})
    return files


def summarise_map_localization(
    map_localization_errors: pd.DataFrame, params: dict
) -> tuple[pd.DataFrame, Figure]:
    """The comparison table (intervals resampled by place, paired comparisons with the reference
    inputs) and the cumulative-error figure."""
    return (
        summarise_localization(map_localization_errors, **params),
        cumulative_error_figure(map_localization_errors),
    )
