"""Node of the ``mapping`` pipeline."""

from __future__ import annotations

import os
import tempfile

import pandas as pd

from night_pipeline.mapping.sfm_map import SfMMap, build_map, map_camera
from night_pipeline.stages import require


def build_day_map(
    frame_index: pd.DataFrame, raw_cameras: dict, stage_plan: dict, params: dict
) -> tuple[SfMMap, dict]:
    """The 3-D map of the reference day traversal (every ``stride``-th frame) from its known poses;
    the map is built in a temporary folder that the catalog's dataset moves into place. Left out
    for a drive without poses."""
    require(stage_plan, "mapping")
    traversal = params["traversal"]
    frames = frame_index[frame_index["traversal"] == traversal].sort_values("frame_id")
    if not len(frames):
        raise ValueError(
            f"mapping.traversal: {traversal!r} has no frames in frame_index "
            f"(it has {sorted(frame_index['traversal'].unique())})"
        )
    frames = frames.iloc[:: int(params.get("stride", 1))]
    out = tempfile.mkdtemp(prefix="night_pipeline_map_")
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(out, 0o777 & ~umask)  # mkdtemp's folder is private (0700); the map is an ordinary output
    report = build_map(
        frames,
        params["raw_root"],
        map_camera(frames, raw_cameras, traversal),
        out,
        name=traversal,
        **params["build"],
    )
    return SfMMap(out), {"traversal": traversal, **report}
