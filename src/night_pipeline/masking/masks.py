"""Masks of potentially moving objects, and the masking a pose regressor sees.

The masking study (Cimarelli et al.) standardises every input channel with the mean and
standard deviation computed over the whole dataset, then sets the pixels of detected moving
objects to zero — zero being the dataset's mean after standardisation, as in *cutout*.
"""

from __future__ import annotations

from collections.abc import Iterable

import cv2
import numpy as np
import pandas as pd

from night_pipeline.annotation.masks import decode_rle as coco_decode_rle

# The COCO categories the study masks (its Table 1 and "all the animals").
STUDY_DYNAMIC_CLASSES = (
    "person",
    "bicycle",
    "car",
    "motorcycle",
    "bus",
    "truck",
    "boat",
    "airplane",
    "backpack",
    "handbag",
    "suitcase",
    "umbrella",
    "tie",
    "bird",
    "cat",
    "dog",
    "horse",
    "sheep",
    "cow",
    "elephant",
    "bear",
    "zebra",
    "giraffe",
)
# The study bins test frames by the share of masked pixels of the network's input crop.
FRACTION_BINS = ((0.0, 0.05, "0-5%"), (0.05, 0.15, "5-15%"), (0.15, 0.35, "15-35%"), (0.35, 1.0, ">35%"))


def decode_rle(counts: str, height: int, width: int) -> np.ndarray:
    """Binary mask (bool, ``height x width``) of a COCO compressed RLE string."""
    return coco_decode_rle({"size": [int(height), int(width)], "counts": counts}).astype(bool)


def dynamic_mask(
    instances: pd.DataFrame, height: int, width: int, classes: Iterable[str], dilation_px: int = 0
) -> tuple[np.ndarray, dict[str, int]]:
    """Union of the masks of ``classes`` among one frame's instances.

    ``instances`` holds rows of the ``instances`` table for one frame (columns ``class`` and
    ``rle``). Returns the mask (bool) and the number of objects per masked class. A dilation
    by ``dilation_px`` covers the soft borders a detector's mask misses.
    """
    wanted = set(classes)
    mask = np.zeros((height, width), bool)
    counts: dict[str, int] = {}
    for row in instances.itertuples(index=False):
        cls = row[instances.columns.get_loc("class")]
        if cls not in wanted:
            continue
        mask |= decode_rle(row.rle, height, width)
        counts[cls] = counts.get(cls, 0) + 1
    if dilation_px > 0 and mask.any():
        size = 2 * int(dilation_px) + 1
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
        mask = cv2.dilate(mask.astype(np.uint8), kernel).astype(bool)
    return mask, counts


class ChannelStatistics:
    """Running per-channel mean and standard deviation over a dataset, in one pass.

    Sums are kept in float64 per channel, so streaming thousands of frames neither loses
    precision nor holds the frames in memory.
    """

    def __init__(self) -> None:
        self.count = 0
        self.total: np.ndarray | None = None
        self.total_sq: np.ndarray | None = None

    def add(self, image: np.ndarray) -> None:
        img = np.asarray(image, np.float64)
        if img.ndim == 2:
            img = img[..., None]
        flat = img.reshape(-1, img.shape[-1])
        if self.total is None:
            self.total = np.zeros(flat.shape[1])
            self.total_sq = np.zeros(flat.shape[1])
        if flat.shape[1] != self.total.shape[0]:
            raise ValueError(f"frame has {flat.shape[1]} channels, earlier frames had {self.total.shape[0]}")
        self.total += flat.sum(0)
        self.total_sq += np.square(flat).sum(0)
        self.count += flat.shape[0]

    def result(self) -> dict[str, list[float]]:
        if not self.count:
            raise ValueError("no frames were added: the channel statistics are undefined")
        mean = self.total / self.count
        std = np.sqrt(np.maximum(self.total_sq / self.count - mean**2, 0.0))
        return {"mean": mean.tolist(), "std": np.maximum(std, 1e-6).tolist(), "pixels": int(self.count)}


def masked_standardise(image: np.ndarray, mask: np.ndarray | None, mean, std) -> np.ndarray:
    """Standardise each channel with the dataset's ``mean`` and ``std``, then zero the masked
    pixels. Returns float32 ``(H, W, C)``; ``mask`` (bool, ``H x W``) may be ``None`` (unmasked)."""
    img = np.asarray(image, np.float32)
    if img.ndim == 2:
        img = img[..., None]
    mean = np.asarray(mean, np.float32).reshape(1, 1, -1)
    std = np.asarray(std, np.float32).reshape(1, 1, -1)
    if mean.shape[-1] not in (1, img.shape[-1]):
        raise ValueError(f"{mean.shape[-1]} channel statistics for an image of {img.shape[-1]} channels")
    out = (img - mean) / std
    if mask is not None:
        if mask.shape != img.shape[:2]:
            raise ValueError(f"mask of shape {mask.shape} for an image of shape {img.shape[:2]}")
        out[np.asarray(mask, bool)] = 0.0
    return out


def fraction_bin(fraction: float) -> str:
    """The study's bin label of a masked-pixel fraction in [0, 1]."""
    for lo, hi, label in FRACTION_BINS:
        if lo <= fraction < hi or (hi == 1.0 and fraction == 1.0):
            return label
    raise ValueError(f"masked fraction {fraction!r} is outside [0, 1]")


def fraction_histogram(fractions: Iterable[float]) -> dict[str, int]:
    """Number of frames in each of the study's masked-fraction bins."""
    counts = {label: 0 for *_, label in FRACTION_BINS}
    for f in fractions:
        counts[fraction_bin(float(f))] += 1
    return counts


def mask_iou(predicted: np.ndarray, truth: np.ndarray) -> float:
    """Intersection over union of two binary masks; NaN when both are empty."""
    p, t = np.asarray(predicted, bool), np.asarray(truth, bool)
    union = np.logical_or(p, t).sum()
    return float(np.logical_and(p, t).sum() / union) if union else float("nan")
