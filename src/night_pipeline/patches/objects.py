"""Semantic objects (traffic signs, street lamps) as one table, whether they come from
ground-truth annotations or from a detector's ``instances``."""

from __future__ import annotations

import numpy as np
import pandas as pd

from night_pipeline.annotation.masks import decode_rle, encode_rle

OBJECT_COLUMNS = [
    "frame_id",
    "class",
    "source",
    "score",
    "x0",
    "y0",
    "x1",
    "y1",
    "cx",
    "cy",
    "area",
    "rle",
    "height",
    "width",
    "object_id",
]


def _centroid(mask: np.ndarray) -> tuple[float, float, int]:
    ys, xs = np.nonzero(mask)
    return float(xs.mean()) + 0.5, float(ys.mean()) + 0.5, int(len(xs))


def objects_from_coco(coco: dict, classes: list[str]) -> pd.DataFrame:
    """Objects of ``classes`` in a canonical COCO set (images carry ``frame_id``, annotations
    may carry ``object_id``), with box, mask centroid, area and RLE."""
    names = {c["id"]: c["name"] for c in coco.get("categories", [])}
    images = {im["id"]: im for im in coco.get("images", [])}
    rows = []
    for ann in coco.get("annotations", []):
        cls = names.get(ann["category_id"])
        if cls not in classes:
            continue
        im = images[ann["image_id"]]
        h, w = int(im["height"]), int(im["width"])
        seg = ann["segmentation"]  # canonical annotations are RLE
        mask = decode_rle(seg).astype(bool)
        if not mask.any():
            continue
        cx, cy, area = _centroid(mask)
        ys, xs = np.nonzero(mask)
        counts = seg["counts"] if isinstance(seg["counts"], str) else encode_rle(mask)["counts"]
        rows.append(
            {
                "frame_id": im.get("frame_id"),
                "class": cls,
                "source": "ground_truth",
                "score": 1.0,
                "x0": float(xs.min()),
                "y0": float(ys.min()),
                "x1": float(xs.max() + 1),
                "y1": float(ys.max() + 1),
                "cx": cx,
                "cy": cy,
                "area": area,
                "rle": counts,
                "height": h,
                "width": w,
                "object_id": ann.get("object_id"),
            }
        )
    return pd.DataFrame(rows, columns=OBJECT_COLUMNS)


def objects_from_instances(instances: pd.DataFrame, classes: list[str], min_score: float) -> pd.DataFrame:
    """Objects of ``classes`` among a detector's (or the ground truth's) ``instances`` rows."""
    keep = instances[instances["class"].isin(classes) & (instances["score"] >= min_score)]
    rows = []
    for r in keep.to_dict("records"):
        h, w = int(r["height"]), int(r["width"])
        mask = decode_rle({"size": [h, w], "counts": r["rle"]}).astype(bool)
        if not mask.any():
            continue
        cx, cy, area = _centroid(mask)
        rows.append(
            {
                **{k: r[k] for k in ("frame_id", "class", "source", "rle")},
                "score": float(r["score"]),
                **{k: float(r[k]) for k in ("x0", "y0", "x1", "y1")},
                "cx": cx,
                "cy": cy,
                "area": area,
                "height": h,
                "width": w,
                "object_id": r.get("object_id"),
            }
        )
    return pd.DataFrame(rows, columns=OBJECT_COLUMNS)


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU matrix of boxes ``(N, 4)`` and ``(M, 4)`` given as ``x0, y0, x1, y1``."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ix0 = np.maximum(a[:, None, 0], b[None, :, 0])
    iy0 = np.maximum(a[:, None, 1], b[None, :, 1])
    ix1 = np.minimum(a[:, None, 2], b[None, :, 2])
    iy1 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(ix1 - ix0, 0, None) * np.clip(iy1 - iy0, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    return inter / np.maximum(area_a[:, None] + area_b[None, :] - inter, 1e-9)


def match_to_truth(detections: pd.DataFrame, truth: pd.DataFrame, iou_threshold: float = 0.5) -> pd.Series:
    """For each detection, the ``object_id`` of the ground-truth object of the same class and
    frame it overlaps best (box IoU at least ``iou_threshold``), else ``None``; each truth
    object is matched at most once per frame (greedy by IoU)."""
    out = pd.Series(None, index=detections.index, dtype=object)
    cols = ["x0", "y0", "x1", "y1"]
    for (fid, cls), det in detections.groupby(["frame_id", "class"]):
        gt = truth[(truth["frame_id"] == fid) & (truth["class"] == cls)]
        if not len(gt):
            continue
        iou = box_iou(det[cols].to_numpy(), gt[cols].to_numpy())
        used: set[int] = set()
        for flat in np.argsort(-iou, axis=None):
            i, j = np.unravel_index(flat, iou.shape)
            if iou[i, j] < iou_threshold:
                break
            if det.index[i] in out.dropna().index or j in used:
                continue
            out[det.index[i]] = gt["object_id"].iloc[j]
            used.add(j)
    return out
