"""The pose regressor at night (no Kedro): the UT models on a night traversal's frames as they
are and as each translation method converted them, beside the day frames of the same places."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from night_pipeline.ingestion.sources import POSE_COLUMNS
from night_pipeline.localization.errors import pose_errors, pose_targets
from night_pipeline.localization.settings import (
    bootstrap_settings,
    frame_inputs,
    load_models,
    thresholds,
)
from night_pipeline.localization.stats import summarise_errors
from night_pipeline.translation.compose import by_method

AS_IS = "night as is"
DAY = "day, same places"
COMMON = "converted by every method"  # the frame_set of every row: the same frames in each
OWN_STATS = ("frames", "median_translation_m", "median_rotation_deg")  # + the within_* shares


def common_frame_ids(tested: set, per_method: Mapping[str, set]) -> tuple[set, list[str]]:
    """The frames of one night traversal (``tested``) that every method which converted any of
    them converted (the intersection), and those methods; with no method, all of ``tested``."""
    present = sorted(m for m, ids in per_method.items() if set(ids) & tested)
    common = set(tested)
    for method in present:
        common &= set(per_method[method])
    return common, present


def _converted_by_method(converted_frames: Mapping, methods: list[str] | None) -> dict[str, dict]:
    """``{method: {frame_id: image or loader}}`` from keys ``<method>/<frame_id>``."""
    found = by_method(converted_frames, "converted_frames", "frame_id")
    out = {m: d for m, d in found.items() if methods is None or m in methods}
    absent = sorted(set(methods or []) - set(out))
    if absent:
        raise ValueError(
            f"localization.night.methods names {absent}, absent from converted_frames (it has {sorted(out)})"
        )
    return dict(sorted(out.items()))


def evaluate_night_localization(
    pose_models_ut: Mapping,
    converted_frames: Mapping,
    frame_index: pd.DataFrame,
    channel_statistics: dict,
    params: dict,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    from scipy.spatial import cKDTree

    from night_pipeline.localization.data import FrameSource, PoseFrameDataset
    from night_pipeline.localization.train import predict_poses

    night_p = params.get("night", {})
    traversals, day_trav = night_p["night_traversal"], night_p["day_traversal"]
    traversals = [traversals] if isinstance(traversals, str) else list(traversals)
    per_method = _converted_by_method(converted_frames, night_p.get("methods"))
    day = frame_index[frame_index["traversal"] == day_trav]
    missing = [t for t in traversals if not (frame_index["traversal"] == t).any()]
    if missing or not len(day):
        raise ValueError(
            f"localization.night: traversal(s) {missing or [day_trav]} have no frames in frame_index"
        )
    converted_ids = (
        set().union(*(set(d) for d in per_method.values()))
        if per_method
        else set(frame_index.loc[frame_index["traversal"].isin(traversals), "frame_id"])
    )
    unknown = sorted(converted_ids - set(frame_index["frame_id"]))
    if unknown:
        raise ValueError(
            f"converted_frames holds {len(unknown)} frame(s) not in frame_index, e.g. {unknown[:5]}"
        )
    tree = cKDTree(pose_targets(day)[:, :3])
    sets, common_by = [], {}
    for night_trav in traversals:  # other night traversals' converted frames are not tested here
        is_tested = (frame_index["traversal"] == night_trav) & frame_index["frame_id"].isin(converted_ids)
        night = frame_index[is_tested].reset_index(drop=True)
        if not len(night):
            raise ValueError(
                f"converted_frames holds no frame of night traversal {night_trav!r} "
                "(localization.night.night_traversal)"
            )
        common, present = common_frame_ids(set(night["frame_id"]), per_method)
        if not common:
            raise ValueError(
                f"no frame of night traversal {night_trav!r} was converted by every method "
                f"{present}: the rows would not be on the same frames"
            )
        common_by[night_trav] = common
        common_night = night[night["frame_id"].isin(common)].reset_index(drop=True)
        _, nearest = tree.query(pose_targets(common_night)[:, :3])
        day_ref = day.iloc[np.unique(nearest)].reset_index(drop=True)
        sets.append((AS_IS, None, night_trav, common_night, None, night_trav))
        for method in present:  # a method that converted none of this traversal's frames has no row
            images = per_method[method]
            own = night[night["frame_id"].isin(images)].reset_index(drop=True)
            sets.append((f"night → {method}", method, night_trav, own, images, night_trav))
        sets.append((DAY, None, day_trav, day_ref, None, night_trav))
    bs = int(params.get("eval", {}).get("batch_size", 32))
    boot, thr = bootstrap_settings(params), thresholds(params)
    rows, per_frame = [], []
    for backbone, model in load_models(pose_models_ut).items():
        for name, method, trav, frames, images, night_trav in sets:
            source = FrameSource(params.get("image_root"), images=images)
            ds = PoseFrameDataset(frames, source, frame_inputs(params, channel_statistics))
            pred, _ = predict_poses(model, ds, bs, params.get("device", "auto"))
            t, r = pose_errors(pred, ds.poses)
            # every row on the same frames (a method's own frames, beside, as own_*); the day row
            # is at the common frames' places already
            on = (
                frames["frame_id"].isin(common_by[night_trav]).to_numpy()
                if images is not None
                else np.ones(len(frames), bool)
            )
            row = {
                "backbone": backbone,
                "input": name,
                "method": method or "",
                "traversal": trav,
                "night_traversal": night_trav,  # the day row: at that traversal's places
                "frame_set": COMMON,
                **summarise_errors(t[on], r[on], boot, thresholds=thr),
            }
            if images is not None:
                own = summarise_errors(t, r, boot, thresholds=thr)
                row.update(
                    {f"own_{k}": v for k, v in own.items() if k in OWN_STATS or k.startswith("within_")}
                )
            rows.append(row)
            table = frames[["frame_id", "traversal", "condition"]].copy()
            table["backbone"], table["input"], table["method"] = backbone, name, method or ""
            table[[f"pred_{c}" for c in POSE_COLUMNS]] = pred
            table["translation_error_m"], table["rotation_error_deg"] = t, r
            table["in_common_frames"] = on  # False: a method's own frame, outside the table's rows
            per_frame.append(table)
    return pd.DataFrame(rows), pd.concat(per_frame, ignore_index=True)
