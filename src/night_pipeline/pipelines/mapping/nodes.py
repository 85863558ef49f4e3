"""Node of the ``mapping`` pipeline."""

from __future__ import annotations

import os
import shutil
import tempfile

import pandas as pd

from night_pipeline.mapping.sfm_from_images import TooFewRegistered, reconstruct_maps
from night_pipeline.mapping.sfm_map import SfMMaps, build_maps, map_cameras
from night_pipeline.stages import StageSkipped, posed, require


def build_day_maps(
    frame_index: pd.DataFrame, raw_cameras: dict, stage_plan: dict, params: dict
) -> tuple[SfMMaps, dict]:
    """The 3-D maps of the reference day traversal (every ``stride``-th frame), one per feature
    configuration of ``mapping.features`` (``sfm_maps``), and their statistics (``map_report``:
    the first map's at the top level, every map's under ``maps``). The maps are built in a
    temporary folder that the catalog's dataset moves into place.

    From the known poses (``mapping.build``: triangulation) where the stage plan's mapping gate
    says ``method: triangulation``; from the images alone (``mapping.sfm``: pycolmap's incremental
    mapping, ``sfm_from_images.reconstruct_maps``) where it says ``sfm_from_images`` — the
    traversal's frames lack poses — each map aligned to the frames' poses or GPS fixes where
    there are any, else scale-free; its report adds ``method``, ``placed``, ``registered_share``
    and the aligned camera errors. Left out for a drive without poses when ``mapping.sfm`` is
    not enabled, and when SfM registers too few frames (the reason says how many)."""
    require(stage_plan, "mapping")
    traversal = params["traversal"]
    frames = frame_index[frame_index["traversal"] == traversal].sort_values("frame_id")
    if not len(frames):
        raise ValueError(
            f"mapping.traversal: {traversal!r} has no frames in frame_index "
            f"(it has {sorted(frame_index['traversal'].unique())})"
        )
    frames = frames.iloc[:: int(params.get("stride", 1))]
    cameras = map_cameras(frames, raw_cameras, traversal)
    # the plan's method; a plan without one (older runs): from the frames' poses
    method = stage_plan["mapping"].get("method") or (
        "triangulation" if posed(frames).all() else "sfm_from_images"
    )
    out = tempfile.mkdtemp(prefix="night_pipeline_maps_")
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(out, 0o777 & ~umask)  # mkdtemp's folder is private (0700); the maps are ordinary outputs
    if method == "sfm_from_images":
        if len(cameras) != 1:
            shutil.rmtree(out, ignore_errors=True)
            raise ValueError(
                f"mapping.sfm: a map from the images alone takes one camera; {traversal} has "
                f"{len(cameras)} ({sorted(cameras)[:5]})"
            )
        sfm = {k: v for k, v in (params.get("sfm") or {}).items() if k != "enabled"}
        try:
            reports = reconstruct_maps(
                frames,
                params["raw_root"],
                out,
                params["features"],
                next(iter(cameras.values())),
                name=traversal,
                **sfm,
            )
        except TooFewRegistered as exc:
            shutil.rmtree(out, ignore_errors=True)
            raise StageSkipped("mapping", f"SfM from the images of {traversal!r} failed: {exc}") from exc
    else:
        reports = build_maps(
            frames, params["raw_root"], cameras, out, params["features"], name=traversal, **params["build"]
        )
    first = next(iter(reports.values()))
    return SfMMaps(out), {"traversal": traversal, **first, "maps": reports}
