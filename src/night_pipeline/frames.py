"""One reader of frame files: every stage that opens an image reads it through :func:`read_frame`,
so bit depth and channels are handled in one place (ingestion decodes from bytes it has hashed,
and the catalog's image datasets decode their own partitions)."""

from __future__ import annotations

import os

import cv2
import numpy as np

from night_pipeline.ingestion.decode import to_gray

MODES = ("unchanged", "gray8", "rgb01")


def to_gray8(img: np.ndarray) -> np.ndarray:
    """8-bit grayscale of an image of any depth and channel count, scaled by its dtype's range
    (never by the frame's own maximum, which would brighten each dark frame differently)."""
    img = to_gray(img)
    if img.dtype != np.uint8:
        top = float(np.iinfo(img.dtype).max) if np.issubdtype(img.dtype, np.integer) else 1.0
        img = np.clip(img.astype(np.float32) * (255.0 / top), 0, 255).astype(np.uint8)
    return img


def to_rgb01(img: np.ndarray) -> np.ndarray:
    """float32 ``(H, W, 3)`` RGB in 0..1 of an 8- or 16-bit gray or colour image (gray repeated)."""
    scale = 65535.0 if img.dtype == np.uint16 else 255.0
    img = img.astype(np.float32) / scale
    if img.ndim == 2:
        return np.repeat(img[:, :, None], 3, axis=2)
    return cv2.cvtColor(img, cv2.COLOR_BGRA2RGB if img.shape[2] == 4 else cv2.COLOR_BGR2RGB)


def read_frame(path: str | os.PathLike, mode: str = "unchanged") -> np.ndarray:
    """The frame at ``path``: as stored (``unchanged``: any depth, gray or BGR), as 8-bit gray
    (``gray8``) or as 0..1 RGB (``rgb01``). A file OpenCV cannot decode is an error naming it."""
    if mode not in MODES:
        raise ValueError(f"read_frame: mode must be one of {MODES}, got {mode!r}")
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise FileNotFoundError(f"frame {str(path)!r} cannot be read (missing, or not an image OpenCV reads)")
    if mode == "gray8":
        return to_gray8(image)
    if mode == "rgb01":
        return to_rgb01(image)
    return image
