"""Node of the ``mapping`` pipeline."""

from __future__ import annotations

import os
import tempfile

import pandas as pd

from night_pipeline.mapping.sfm_map import SfMMaps, build_maps, map_camera
from night_pipeline.stages import require


def build_day_maps(
    frame_index: pd.DataFrame, raw_cameras: dict, stage_plan: dict, params: dict
) -> tuple[SfMMaps, dict]:
    """The 3-D maps of the reference day traversal (every ``stride``-th frame) from its known
    poses, one per feature configuration of ``mapping.features`` (``sfm_maps``), and their
    statistics (``map_report``: the first map's at the top level, every map's under ``maps``).
    The maps are built in a temporary folder that the catalog's dataset moves into place. Left
    out for a drive without poses."""
    require(stage_plan, "mapping")
    traversal = params["traversal"]
    frames = frame_index[frame_index["traversal"] == traversal].sort_values("frame_id")
    if not len(frames):
        raise ValueError(
            f"mapping.traversal: {traversal!r} has no frames in frame_index "
            f"(it has {sorted(frame_index['traversal'].unique())})"
        )
    frames = frames.iloc[:: int(params.get("stride", 1))]
    out = tempfile.mkdtemp(prefix="night_pipeline_maps_")
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(out, 0o777 & ~umask)  # mkdtemp's folder is private (0700); the maps are ordinary outputs
    reports = build_maps(
        frames,
        params["raw_root"],
        map_camera(frames, raw_cameras, traversal),
        out,
        params["features"],
        name=traversal,
        **params["build"],
    )
    first = next(iter(reports.values()))
    return SfMMaps(out), {"traversal": traversal, **first, "maps": reports}
