"""Mask encodings shared by the annotation and segmentation domains (COCO RLE, polygons)."""

from __future__ import annotations

import numpy as np
from pycocotools import mask as mask_utils


def encode_rle(mask: np.ndarray) -> dict:
    """Binary ``(H, W)`` mask -> COCO compressed RLE ``{"size": [H, W], "counts": str}``."""
    rle = mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))
    return {"size": [int(rle["size"][0]), int(rle["size"][1])], "counts": rle["counts"].decode("ascii")}


def decode_rle(rle: dict) -> np.ndarray:
    """COCO RLE (compressed string/bytes counts or uncompressed list counts) -> ``uint8`` ``(H, W)`` mask."""
    height, width = (int(v) for v in rle["size"])
    counts = rle["counts"]
    if isinstance(counts, list):
        compressed = mask_utils.frPyObjects({"size": [height, width], "counts": counts}, height, width)
    else:
        compressed = {
            "size": [height, width],
            "counts": counts.encode("ascii") if isinstance(counts, str) else counts,
        }
    return mask_utils.decode(compressed).astype(np.uint8)


def rle_area(rle: dict) -> int:
    """Pixel count of an RLE mask."""
    return int(decode_rle(rle).sum())


def rle_bbox(rle: dict) -> list[float]:
    """Tight ``[x, y, w, h]`` box of an RLE mask (zeros when empty)."""
    mask = decode_rle(rle)
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return [0.0, 0.0, 0.0, 0.0]
    return [float(xs.min()), float(ys.min()), float(xs.max() - xs.min() + 1), float(ys.max() - ys.min() + 1)]


def clip_polygon(points: np.ndarray, width: int, height: int) -> tuple[np.ndarray, bool]:
    """Clip polygon vertices ``(N, 2)`` into the image; returns the points and whether any moved."""
    clipped = np.stack([np.clip(points[:, 0], 0, width), np.clip(points[:, 1], 0, height)], axis=1)
    return clipped, bool(np.any(np.abs(clipped - points) > 1e-9))


def polygons_to_rle(polygons: list[list[float]], width: int, height: int) -> dict:
    """COCO polygons (flat ``[x0, y0, x1, y1, ...]`` lists) -> one compressed RLE string."""
    rles = mask_utils.frPyObjects([list(map(float, p)) for p in polygons], height, width)
    merged = mask_utils.merge(rles)
    return {"size": [height, width], "counts": merged["counts"].decode("ascii")}


def box_to_rle(box_xywh: list[float], width: int, height: int) -> dict:
    """A box as a filled mask (for labels that only have boxes)."""
    x, y, w, h = box_xywh
    mask = np.zeros((height, width), np.uint8)
    x0, y0 = max(int(np.floor(x)), 0), max(int(np.floor(y)), 0)
    x1, y1 = min(int(np.ceil(x + w)), width), min(int(np.ceil(y + h)), height)
    mask[y0:y1, x0:x1] = 1
    return encode_rle(mask)
