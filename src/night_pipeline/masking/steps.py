"""The masking stage's steps (no Kedro): dynamic-object masks per frame, the channel statistics of
the standardisation, and the masking metrics against the labels. The ``masking`` pipeline's nodes
call these, and so can a notebook or a study script."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from night_pipeline import checks
from night_pipeline.annotation.masks import decode_rle as decode_coco_rle
from night_pipeline.frames import read_frame
from night_pipeline.masking.masks import (
    FRACTION_BINS,
    ChannelStatistics,
    dynamic_mask,
    fraction_histogram,
    mask_iou,
)
from night_pipeline.parallel import ordered_map


def _frames_of(frame_index: pd.DataFrame, instances: pd.DataFrame):
    by_frame = dict(tuple(instances.groupby("frame_id"))) if len(instances) else {}
    empty = instances.iloc[0:0]
    for row in frame_index.itertuples(index=False):
        yield row, by_frame.get(row.frame_id, empty)


def _mask_row(job: tuple, *, classes: list[str], dilation: int) -> dict:
    """Masked fraction and object counts of one frame."""
    frame_id, traversal, condition, h, w, inst = job
    mask, counts = dynamic_mask(inst, h, w, classes, dilation)
    return {"frame_id": frame_id, "traversal": traversal, "condition": condition,
            "masked_fraction": float(mask.mean()), "objects": int(sum(counts.values())),
            **{f"count_{c}": counts.get(c, 0) for c in classes}}


def build_dynamic_masks(frame_index: pd.DataFrame, instances: pd.DataFrame,
                        params: dict) -> tuple[dict[str, Callable[[], np.ndarray]], pd.DataFrame]:
    """One binary mask (PNG, 0/255) per frame of the configured dynamic classes, and a table of
    masked fraction and object count per class.

    Masks are returned as callables, so the partitioned dataset writes them one at a time.
    """
    classes = list(params["dynamic_classes"])
    dilation = int(params.get("dilation_px", 0))
    min_score = float(params.get("min_score", 0.0))
    if len(instances) and "score" in instances:
        instances = instances[instances["score"] >= min_score]
    frames = list(_frames_of(frame_index, instances))
    bar = {"total": len(frames), "desc": "dynamic masks", "unit": "frame"}
    work = partial(_mask_row, classes=classes, dilation=dilation)
    jobs = ((f.frame_id, f.traversal, f.condition, int(f.height), int(f.width), inst) for f, inst in frames)
    rows = list(ordered_map(work, jobs, workers=_workers(params), chunksize=int(params.get("chunksize", 16)),
                            progress=bar))
    masks = {}
    for frame, inst in frames:
        def save(inst=inst, h=int(frame.height), w=int(frame.width)) -> np.ndarray:
            return dynamic_mask(inst, h, w, classes, dilation)[0].astype(np.uint8) * 255

        masks[frame.frame_id] = save
    return masks, pd.DataFrame(rows)


def _truth_masks(annotations: dict, classes: set[str]) -> dict[str, np.ndarray]:
    """Union of the ground-truth masks of ``classes`` per frame id, from canonical COCO."""
    names = {c["id"]: c["name"] for c in annotations.get("categories", [])}
    images = {im["id"]: im for im in annotations.get("images", [])}
    out: dict[str, np.ndarray] = {}
    for ann in annotations.get("annotations", []):
        if names.get(ann["category_id"]) not in classes:
            continue
        im = images[ann["image_id"]]
        m = decode_coco_rle(ann["segmentation"]).astype(bool)  # canonical annotations are RLE
        fid = im.get("frame_id", im.get("file_name"))
        out[fid] = out[fid] | m if fid in out else m
    return out


def compute_masking_metrics(mask_stats: pd.DataFrame, instances: pd.DataFrame, annotations: dict,
                            frame_index: pd.DataFrame, params: dict) -> dict:
    """The distribution of masked fractions in the study's bins, the classes the instance
    source cannot produce, and — where ground truth exists and the masks were predicted — the
    IoU of predicted against ground-truth dynamic masks."""
    classes = list(params["dynamic_classes"])
    known = {c["name"] for c in annotations.get("categories", [])} | set(instances.get("class", []))
    sources = sorted(set(instances["source"])) if len(instances) else []
    metrics: dict = {
        "instance_source": sources,
        "dynamic_classes": classes,
        "classes_not_produced": [c for c in classes if c not in known],
        "frames": int(len(mask_stats)),
        "frames_with_dynamic_objects": int((mask_stats["objects"] > 0).sum()) if len(mask_stats) else 0,
        "bins": [label for *_, label in FRACTION_BINS],
        "masked_fraction_histogram": fraction_histogram(mask_stats["masked_fraction"]),
        "masked_fraction_histogram_by_condition": {
            cond: fraction_histogram(g["masked_fraction"]) for cond, g in mask_stats.groupby("condition")},
        "mean_masked_fraction": float(mask_stats["masked_fraction"].mean()) if len(mask_stats) else None,
        "objects_per_class": {c: int(mask_stats[f"count_{c}"].sum()) for c in classes
                              if f"count_{c}" in mask_stats},
    }
    if sources == ["predicted"] and annotations.get("annotations"):
        truth = _truth_masks(annotations, set(classes))
        predicted = _frames_of(frame_index, instances[instances["score"] >= params.get("min_score", 0.0)])
        inter = union = 0
        per_frame = []
        for frame, inst in predicted:
            if frame.frame_id not in truth and not len(inst):
                continue
            h, w = int(frame.height), int(frame.width)
            pred, _ = dynamic_mask(inst, h, w, classes, int(params.get("dilation_px", 0)))
            gt = truth.get(frame.frame_id, np.zeros((h, w), bool))
            inter += int(np.logical_and(pred, gt).sum())
            union += int(np.logical_or(pred, gt).sum())
            per_frame.append({"condition": frame.condition, "iou": mask_iou(pred, gt)})
        table = pd.DataFrame(per_frame, columns=["condition", "iou"])
        metrics["iou_vs_ground_truth"] = {
            "pixel_iou": inter / union if union else None,
            "mean_frame_iou": float(table["iou"].mean()) if len(table) else None,
            "by_condition": {c: float(g["iou"].mean()) for c, g in table.groupby("condition")},
            "frames": int(len(table)),
        }
    else:
        metrics["iou_vs_ground_truth"] = {
            "note": "masks come from ground-truth instances; IoU against ground truth is 1 by construction"
            if sources == ["ground_truth"] else "no ground truth to compare with"}
    return metrics


def compute_channel_statistics(frame_index: pd.DataFrame, params: dict) -> dict:
    """Per-channel mean and standard deviation over the dataset's frames (the study computes
    them over the whole dataset), streamed so memory does not grow with the frame count."""
    root = Path(params["raw_root"])
    stride = max(1, int(params.get("statistics_stride", 1)))
    frames = frame_index.iloc[::stride]
    stats = ChannelStatistics()
    for rel in tqdm(frames["path"], desc="channel statistics", unit="frame"):
        stats.add(read_frame(root / rel))
    return {**stats.result(), "frames": int(len(frames)), "stride": stride}


def _workers(params: dict) -> int:
    return checks.workers("masking.workers", params.get("workers", 1))
