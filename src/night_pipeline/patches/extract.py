"""The patch stage's steps (no Kedro): the semantic-object table with identities, pixel-aligned
night/day patch pairs around traffic signs, street lamps located in 3-D, and the check that the
patch size suits every enabled translator. Tables and dicts in, tables out: the ``patches``
pipeline's nodes call these, and so can a notebook or a study script."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.frames import read_frame
from night_pipeline.geometry import Intrinsics, quaternion_to_rotation
from night_pipeline.masking.masks import decode_rle
from night_pipeline.parallel import ordered_map
from night_pipeline.patches.align import align_object, centred_window, cut_pair
from night_pipeline.patches.objects import match_to_truth, objects_from_coco, objects_from_instances
from night_pipeline.patches.tracks import link_tracks, triangulate_rays

PATCH_COLUMNS = [
    "patch_id",
    "night_frame_id",
    "day_frame_id",
    "class",
    "object_id",
    "source",
    "true_object",
    "split",
    "cx",
    "cy",
    "x0",
    "y0",
    "x1",
    "y1",
    "patch_x0",
    "patch_y0",
    "size",
    "object_coverage",
    "alignment_score",
    "parallax_dx",
    "parallax_dy",
    "scale",
]


def check_translation_sizes(params: dict, translation: dict) -> dict:
    """Before any work: the patch size must be what the patch translator is built for, and
    every enabled translator must take its input size (a U-Net of depth d needs multiples of
    2^d). The message names the numbers."""
    from night_pipeline.translation.registry import build_translator, configured_method

    size = int(params["patch_size"])
    methods = translation.get("methods", {})
    checked = {}
    for name in translation.get("enabled", []):
        kind, method = configured_method(name, methods)
        if "image_size" in method and int(method["image_size"]) != size:
            raise ValueError(
                f"patches.patch_size is {size} but translation.methods.{name}.image_size is "
                f"{method['image_size']}: they must agree"
            )
        try:
            build_translator(kind, method, device="cpu")
        except ValueError as exc:
            raise ValueError(f"translation.methods.{name} cannot take its input: {exc}") from exc
        checked[name] = {k: method[k] for k in ("image_size", "frame_size", "depth") if k in method}
    return {"patch_size": size, "methods": checked}


def collect_semantic_objects(
    frame_index: pd.DataFrame,
    annotations: dict,
    instances: pd.DataFrame,
    data_split: pd.DataFrame,
    params: dict,
) -> pd.DataFrame:
    """One table of the static semantic objects the later nodes use, with a stable identity.

    Training objects come from the labelled frames (ground truth, as the thesis cropped its
    training patches from its segmentation set); test objects come from the configured
    instance source on test frames. Detections get a track id across consecutive frames and,
    where ground truth exists, the id of the true object they overlap.
    """
    classes = sorted(set(params["patch_classes"]) | set(params["lamp_classes"]))
    frames = frame_index[["frame_id", "traversal", "condition", "seq"]].merge(
        data_split[["frame_id", "split", "place_id"]], on="frame_id", how="left"
    )
    truth = objects_from_coco(annotations, classes)
    detected = objects_from_instances(instances, classes, float(params["min_score"]))
    truth["role"] = "labelled"
    detected["role"] = "detected"
    both = pd.concat([truth, detected], ignore_index=True).merge(frames, on="frame_id", how="inner")
    # labels of test frames stay unseen: only the detector looks at test frames
    both = both[(both["role"] == "detected") | (both["split"] != "test")].reset_index(drop=True)
    det = both["role"] == "detected"
    both["track_id"] = link_tracks(both[det], max_gap=int(params.get("track_max_gap", 2))).reindex(both.index)
    both["truth_object_id"] = both["object_id"]
    if det.any() and len(truth):
        both.loc[det, "truth_object_id"] = match_to_truth(both[det], truth, 0.5)
    # one identity per physical object: the true one when known, else the track
    both["object_id"] = both["truth_object_id"].where(both["truth_object_id"].notna(), both["track_id"])
    return both.reset_index(drop=True)


def _load(root: Path, rel: str) -> np.ndarray:
    return read_frame(root / rel, "gray8")


def _object_splits(objects: pd.DataFrame) -> pd.Series:
    """The split each physical object belongs to: that of the frame where it looks largest,
    so one sign never lands on both sides of a split."""
    best = objects.sort_values("area", ascending=False).drop_duplicates("object_id")
    return best.set_index("object_id")["split"]


def _frame_patch_pairs(job: tuple, cut: dict) -> tuple[list[dict], dict[str, np.ndarray], Counter]:
    """The patch pairs of one verified night frame: its rows, ``night | day`` images and drop
    reasons; ``cut``: root, size, min_area, threshold, align_on, margin, search."""
    frame_id, group, night_path, day_frame_id, day_path, day_to_night = job
    root, size, min_area, threshold = cut["root"], cut["size"], cut["min_area"], cut["threshold"]
    align_on, margin, search = cut["align_on"], cut["margin"], cut["search"]
    night, day = _load(root, night_path), _load(root, day_path)
    h, w = night.shape
    rows, images, dropped = [], {}, Counter()
    for k, obj in enumerate(group.itertuples(index=False)):
        if obj.split != obj.object_split:
            dropped["object_belongs_to_another_split"] += 1
            continue
        if obj.area < min_area:
            dropped["object_too_small"] += 1
            continue
        x0, y0 = centred_window(obj.cx, obj.cy, size, w, h)
        if align_on == "patch":  # the whole window, where the pair's keypoints are
            window = (x0, y0, x0 + size, y0 + size)
            aligned = align_object(night, day, day_to_night, window, margin_px=0, search_px=search)
        else:  # the object's box and a margin: the sign itself, whatever its background does
            box = tuple(int(round(v)) for v in (obj.x0, obj.y0, obj.x1, obj.y1))
            aligned = align_object(night, day, day_to_night, box, margin_px=margin, search_px=search)
        if aligned.score < threshold:
            dropped["alignment_below_threshold"] += 1
            continue
        night_patch, day_patch, inside = cut_pair(night, day, aligned.night_to_day, (x0, y0), size)
        if inside < 1.0:
            dropped["day_patch_leaves_day_frame"] += 1
            continue
        mask = decode_rle(obj.rle, h, w)
        patch_id = f"{frame_id}_{k:02d}"
        rows.append({
            "patch_id": patch_id, "night_frame_id": frame_id, "day_frame_id": day_frame_id,
            "class": obj.cls, "object_id": obj.object_id, "source": obj.source,
            "true_object": bool(pd.notna(obj.truth_object_id)), "split": obj.split,
            "cx": obj.cx, "cy": obj.cy, "x0": obj.x0, "y0": obj.y0, "x1": obj.x1, "y1": obj.y1,
            "patch_x0": x0, "patch_y0": y0, "size": size,
            "object_coverage": float(mask[y0 : y0 + size, x0 : x0 + size].mean()),
            "alignment_score": aligned.score, "parallax_dx": aligned.shift_px[0],
            "parallax_dy": aligned.shift_px[1], "scale": aligned.scale,
        })
        images[patch_id] = np.hstack([night_patch, day_patch])
    return rows, images, dropped


def extract_patch_pairs(
    semantic_objects: pd.DataFrame,
    frame_index: pd.DataFrame,
    frame_pairs: pd.DataFrame,
    params: dict,
    *,
    one_split_per_object: bool = True,
) -> tuple[dict[str, Callable[[], np.ndarray]], pd.DataFrame, dict]:
    """Square patches around every patch-class object in a verified night frame, each with the
    pixel-aligned day patch of the same place (the frame homography refined on the patch window,
    or on the object's box with ``align_on: object``).
    ``one_split_per_object``: a sign's patches all go to the split of the frame where it looks
    largest (unseen places); off for a protocol whose test drive revisits the training signs.

    Returns the pairs as ``night | day`` images side by side (the aligned A|B form pix2pix
    readers know; A is the night input), the ``patches`` index and the report.
    """
    root = Path(params["raw_root"])
    size = int(params["patch_size"])
    min_area = int(params.get("min_object_area_px", 30))
    threshold = float(params["min_alignment_score"])
    align_on = params.get("align_on", "patch")
    if align_on not in ("patch", "object"):
        raise ValueError(f"patches.align_on must be 'patch' or 'object', got {align_on!r}")
    so = semantic_objects.rename(columns={"class": "cls"})
    # training patches from labelled frames, test patches from the instance source on test frames
    usable = ((so["role"] == "labelled") & (so["split"] != "test")) | (
        (so["role"] == "detected") & (so["split"] == "test")
    )
    objs = so[usable & so["cls"].isin(params["patch_classes"]) & (so["condition"] == "night")].copy()
    objs["object_split"] = (
        objs["object_id"].map(_object_splits(objs)) if one_split_per_object else objs["split"]
    )
    pairs = frame_pairs.set_index("night_frame_id")
    paths = frame_index.set_index("frame_id")["path"]
    dropped: Counter = Counter()
    rows, images = [], {}
    jobs = []
    for frame_id, group in objs.groupby("frame_id", sort=True):
        pair = pairs.loc[frame_id] if frame_id in pairs.index else None
        if pair is None or pair["status"] != "verified":
            dropped["night_frame_not_verified"] += len(group)
            continue
        jobs.append((frame_id, group, paths[frame_id], pair["day_frame_id"], paths[pair["day_frame_id"]],
                     np.asarray(pair["homography"], float).reshape(3, 3)))
    bar = {"total": len(jobs), "desc": "patch pairs", "unit": "frame"}
    cut = {"root": root, "size": size, "min_area": min_area, "threshold": threshold, "align_on": align_on,
           "margin": int(params.get("margin_px", 8)), "search": int(params.get("search_px", 24))}
    work = partial(_frame_patch_pairs, cut=cut)
    for frame_rows, frame_images, frame_dropped in ordered_map(
            work, jobs, workers=_workers(params), chunksize=int(params.get("chunksize", 4)), progress=bar):
        rows += frame_rows
        dropped.update(frame_dropped)
        images.update({pid: (lambda img=img: img) for pid, img in frame_images.items()})
    index = pd.DataFrame(rows, columns=PATCH_COLUMNS)
    report = _patch_report(index, objs, dropped, params)
    return images, index, report


def _patch_report(index: pd.DataFrame, objs: pd.DataFrame, dropped: Counter, params: dict) -> dict:
    test_objects = objs[objs["split"] == "test"]
    report = {
        "patch_size": int(params["patch_size"]),
        "pairs_per_split": {s: int(n) for s, n in index["split"].value_counts().sort_index().items()},
        "distinct_objects_per_split": {s: int(g["object_id"].nunique()) for s, g in index.groupby("split")},
        "dropped": {k: int(v) for k, v in sorted(dropped.items())},
        "source_per_split": {s: sorted(g["source"].unique()) for s, g in index.groupby("split")},
        "median_parallax_px": float(np.hypot(index["parallax_dx"], index["parallax_dy"]).median())
        if len(index)
        else None,
        "median_object_coverage": float(index["object_coverage"].median()) if len(index) else None,
    }
    detected = test_objects[test_objects["role"] == "detected"]
    if len(detected):
        report["test_objects"] = {
            "instance_source": sorted(detected["source"].unique()),
            "detections": int(len(detected)),
            "matched_to_ground_truth": int(detected["truth_object_id"].notna().sum()),
            "true_objects_found": int(detected["truth_object_id"].dropna().nunique()),
        }
    return report


def locate_street_lamps(
    semantic_objects: pd.DataFrame, frame_index: pd.DataFrame, raw_cameras: dict, params: dict
) -> pd.DataFrame:
    """Street-lamp detections with their centroid and box, and per lamp (identity across
    consecutive frames) a 3-D position triangulated from its detections where poses exist."""
    lamps = semantic_objects[
        semantic_objects["class"].isin(params["lamp_classes"]) & (semantic_objects["role"] == "detected")
    ]
    frames = frame_index.set_index("frame_id")
    cols = [
        "frame_id",
        "object_id",
        "track_id",
        "condition",
        "cx",
        "cy",
        "x0",
        "y0",
        "x1",
        "y1",
        "score",
        "source",
        "lamp_x",
        "lamp_y",
        "lamp_z",
        "triangulation_rms_m",
        "views",
    ]
    if not len(lamps):
        return pd.DataFrame(columns=cols)
    positions = {}
    for track, group in lamps.groupby("track_id"):
        if len(group) < int(params.get("min_lamp_views", 3)):
            continue
        meta = frames.loc[group["frame_id"]]
        if meta[["x", "qw"]].isna().any().any():
            continue
        origins, directions = [], []
        for (_, obj), (_, pose) in zip(group.iterrows(), meta.iterrows(), strict=True):
            cam = raw_cameras.get(pose["camera"]) or next(iter(raw_cameras.values()))
            intr = Intrinsics(cam["width"], cam["height"], cam["fx"], cam["fy"], cam["cx"], cam["cy"])
            ray = np.linalg.inv(intr.matrix) @ [obj.cx, obj.cy, 1.0]
            origins.append(pose[["x", "y", "z"]].to_numpy(float))
            directions.append(quaternion_to_rotation(pose[["qw", "qx", "qy", "qz"]].to_numpy(float)) @ ray)
        try:
            point, rms = triangulate_rays(np.array(origins), np.array(directions))
        except ValueError:
            continue
        positions[track] = (*point, rms, len(group))
    out = lamps.copy()
    for i, name in enumerate(["lamp_x", "lamp_y", "lamp_z", "triangulation_rms_m", "views"]):
        out[name] = out["track_id"].map({k: v[i] for k, v in positions.items()})
    return out[cols].reset_index(drop=True)


def _workers(params: dict) -> int:
    return checks.workers("patches.workers", params.get("workers", 1))
