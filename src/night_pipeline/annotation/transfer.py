"""Label transfer: day masks carried onto the paired night frame through the pair homography."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.annotation.masks import decode_rle, encode_rle


def warp_mask(mask: np.ndarray, homography: np.ndarray, width: int, height: int) -> np.ndarray:
    """Warp a binary day mask into night pixel coordinates (``homography`` maps day -> night)."""
    return cv2.warpPerspective(
        mask.astype(np.uint8), homography, (int(width), int(height)), flags=cv2.INTER_NEAREST, borderValue=0
    )


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 0.0


def transfer_labels(
    coco: dict,
    pairs: pd.DataFrame,
    classes: list[str],
    statuses: list[str],
    **thresholds: Any,
) -> tuple[dict, dict]:
    """Night annotations made from day labels of ``classes`` over pairs whose ``status`` is in ``statuses``.

    Returns a COCO dict (night images, transferred annotations with the day ``object_id`` and
    ``transferred_from``) and agreement with the night ground truth where the night frame is labelled:
    per transferred object, mask IoU with the night annotation of the same ``object_id`` (static objects
    keep their id across traversals), else the best IoU with any night annotation of the class.
    ``thresholds``: ``min_area_px`` (4), the smallest transferred mask, and ``iou_threshold`` (0.5).
    """
    t = checks.with_defaults(
        {"min_area_px": 4, "iou_threshold": 0.5}, thresholds, "annotation.label_transfer"
    )
    min_area_px, iou_threshold = t["min_area_px"], t["iou_threshold"]
    checks.integer("annotation.label_transfer.min_area_px", min_area_px, 0)
    checks.number("annotation.label_transfer.iou_threshold", iou_threshold, low=0, high=1)
    cat_ids = {c["name"]: c["id"] for c in coco["categories"]}
    wanted = {cat_ids[c] for c in classes if c in cat_ids}
    image_by_frame = {im["frame_id"]: im for im in coco["images"]}
    anns_by_image: dict[int, list[dict]] = {}
    for a in coco["annotations"]:
        anns_by_image.setdefault(a["image_id"], []).append(a)
    out_images, out_anns, ious, per_class = [], [], [], {}
    counts = {
        "pairs_used": 0,
        "pairs_skipped_status": 0,
        "pairs_without_day_labels": 0,
        "transferred": 0,
        "dropped_outside": 0,
        "matched_by_object_id": 0,
        "night_labelled_pairs": 0,
    }
    for pair in pairs.itertuples(index=False):
        if pair.status not in statuses or pair.day_frame_id is None or pair.homography is None:
            counts["pairs_skipped_status"] += 1
            continue
        day_im = image_by_frame.get(pair.day_frame_id)
        if day_im is None:
            counts["pairs_without_day_labels"] += 1
            continue
        night_im = image_by_frame.get(pair.night_frame_id)
        h_mat = np.asarray(list(pair.homography), float).reshape(3, 3)
        width = night_im["width"] if night_im else day_im["width"]
        height = night_im["height"] if night_im else day_im["height"]
        counts["pairs_used"] += 1
        night_anns = (
            [a for a in anns_by_image.get(night_im["id"], []) if a["category_id"] in wanted]
            if night_im
            else []
        )
        if night_im:
            counts["night_labelled_pairs"] += 1
        image_id = len(out_images) + 1
        out_images.append(
            {
                "id": image_id,
                "frame_id": pair.night_frame_id,
                "file_name": night_im["file_name"] if night_im else "",
                "width": width,
                "height": height,
                "transferred_from": pair.day_frame_id,
            }
        )
        for a in anns_by_image.get(day_im["id"], []):
            if a["category_id"] not in wanted:
                continue
            warped = warp_mask(decode_rle(a["segmentation"]), h_mat, width, height)
            if warped.sum() < min_area_px:
                counts["dropped_outside"] += 1
                continue
            ys, xs = np.nonzero(warped)
            out_anns.append(
                {
                    "id": len(out_anns) + 1,
                    "image_id": image_id,
                    "category_id": a["category_id"],
                    "segmentation": encode_rle(warped),
                    "area": int(warped.sum()),
                    "bbox": [
                        int(xs.min()),
                        int(ys.min()),
                        int(xs.max() - xs.min() + 1),
                        int(ys.max() - ys.min() + 1),
                    ],
                    "iscrowd": 0,
                    "object_id": a.get("object_id"),
                    "transferred_from": pair.day_frame_id,
                }
            )
            counts["transferred"] += 1
            if night_im:
                same = [n for n in night_anns if n.get("object_id") == a.get("object_id")]
                if same:
                    counts["matched_by_object_id"] += 1
                candidates = same or night_anns
                best = max((_iou(warped, decode_rle(n["segmentation"])) for n in candidates), default=0.0)
                ious.append(best)
                name = next(c["name"] for c in coco["categories"] if c["id"] == a["category_id"])
                per_class.setdefault(name, []).append(best)
    agreement = {
        "objects_compared": len(ious),
        "mean_mask_iou": round(float(np.mean(ious)), 4) if ious else None,
        "median_mask_iou": round(float(np.median(ious)), 4) if ious else None,
        f"share_iou_ge_{iou_threshold}": round(float(np.mean(np.array(ious) >= iou_threshold)), 4)
        if ious
        else None,
        "per_class_mean_iou": {k: round(float(np.mean(v)), 4) for k, v in sorted(per_class.items())},
    }
    transferred = {
        "info": {"description": "day labels transferred to night frames through the pair homography"},
        "images": out_images,
        "annotations": out_anns,
        "categories": coco["categories"],
    }
    return transferred, {
        **counts,
        "agreement": agreement,
        "classes": list(classes),
        "statuses": list(statuses),
    }
