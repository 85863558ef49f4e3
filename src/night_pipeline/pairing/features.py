"""ORB features on contrast-normalised images.

Night and day frames differ most in brightness and contrast; CLAHE (contrast-limited adaptive
histogram equalisation) on the grayscale image makes their local gradients comparable before
ORB. Large frames are first scaled down to ``max_side`` pixels; keypoints are returned in the
frame's own pixel coordinates, so homographies refer to the original images.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from night_pipeline import checks
from night_pipeline.frames import to_gray8


@dataclass(frozen=True)
class Features:
    """Keypoints (``(N, 2)`` float32, original pixel coordinates) and ORB descriptors."""

    points: np.ndarray
    descriptors: np.ndarray
    width: int
    height: int
    scale: float  # working image = original * scale


# the shortest side of a working image: ingestion's floor (ingestion.min_side >= 16)
MIN_WORK_SIDE = 16


def normalise(
    img: np.ndarray, *, max_side: int = 640, clahe_clip: float = 3.0, clahe_tiles: int = 8
) -> tuple[np.ndarray, float]:
    """Grayscale, scaled so its longer side is at most ``max_side``, CLAHE-equalised.

    A very elongated frame keeps a shorter side of at least ``MIN_WORK_SIDE`` (its longer side
    then exceeds ``max_side``): scaled to ``max_side`` a 16 x 20000 frame became 1 x 640, and ORB
    failed on it inside OpenCV's resize. Returns the working image and its scale relative to the
    original.
    """
    gray = to_gray8(img)
    h, w = gray.shape
    scale = min(1.0, max(float(max_side) / max(h, w), MIN_WORK_SIDE / min(h, w)))
    if scale < 1.0:
        gray = cv2.resize(gray, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_AREA)
    clahe = cv2.createCLAHE(clipLimit=float(clahe_clip), tileGridSize=(int(clahe_tiles), int(clahe_tiles)))
    return clahe.apply(gray), scale


# the working image (longest side, CLAHE) and ORB settings of pairing's features, with defaults
ORB_DEFAULTS: dict[str, Any] = {
    "n_features": 1500,
    "max_side": 640,
    "clahe_clip": 3.0,
    "clahe_tiles": 8,
    "fast_threshold": 10,
}


def extract(img: np.ndarray, **conf: Any) -> Features:
    """ORB keypoints and descriptors of a frame, on its contrast-normalised working image;
    ``conf``: the keys of :data:`ORB_DEFAULTS`."""
    c = checks.with_defaults(ORB_DEFAULTS, conf, "pairing features")
    n_features, fast_threshold = c["n_features"], c["fast_threshold"]
    work, scale = normalise(
        img, max_side=c["max_side"], clahe_clip=c["clahe_clip"], clahe_tiles=c["clahe_tiles"]
    )
    edge = max(8, min(31, min(work.shape) // 8))
    orb = cv2.ORB_create(
        nfeatures=int(n_features), fastThreshold=int(fast_threshold), edgeThreshold=edge, patchSize=edge
    )
    kps, desc = orb.detectAndCompute(work, None)
    if desc is None or not kps:
        pts, desc = np.empty((0, 2), np.float32), np.empty((0, 32), np.uint8)
    else:
        # pixel centres: x_original = (x_work + 0.5) / scale - 0.5
        pts = (np.array([k.pt for k in kps], np.float32) + 0.5) / np.float32(scale) - 0.5
    return Features(
        points=pts, descriptors=desc, width=int(img.shape[1]), height=int(img.shape[0]), scale=scale
    )
