"""Image verification of a day/night candidate pair: ratio test and a RANSAC homography.

Besides the inlier count, a verification measures how far the day frame's content has to
move to land on the night frame: ``flow`` (median displacement of the inlier keypoints) and
``deviation`` (mean displacement of a grid of points under the homography), both as a share
of the image diagonal. Frames of the same place from the same viewpoint need almost no
motion; a frame one metre ahead or behind shows the scene zoomed in or out, which moves
points near the image border by a few per cent of the diagonal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from night_pipeline import checks
from night_pipeline.pairing.features import Features

NO_HOMOGRAPHY = [float("nan")] * 9


@dataclass(frozen=True)
class Verification:
    """The result of matching one night frame against one day frame."""

    inliers: int
    matches: int
    homography: np.ndarray | None  # 3x3, DAY pixel coordinates -> NIGHT pixel coordinates
    flow: float
    deviation: float


FAILED = Verification(0, 0, None, float("inf"), float("inf"))


def ratio_matches(night: Features, day: Features, ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """Day and night points of the matches that pass Lowe's ratio test (Hamming distance)."""
    if len(night.descriptors) < 2 or len(day.descriptors) < 2:
        return np.empty((0, 2), np.float32), np.empty((0, 2), np.float32)
    matcher = cv2.BFMatcher(cv2.NORM_HAMMING)
    knn = matcher.knnMatch(night.descriptors, day.descriptors, k=2)
    qi, ti = [], []
    for pair in knn:
        if len(pair) == 2 and pair[0].distance < ratio * pair[1].distance:
            qi.append(pair[0].queryIdx)
            ti.append(pair[0].trainIdx)
    return day.points[ti], night.points[qi]


def _grid(width: int, height: int, n: int = 5) -> np.ndarray:
    xs, ys = np.meshgrid(np.linspace(0, width - 1, n), np.linspace(0, height - 1, n))
    return np.column_stack([xs.ravel(), ys.ravel()]).astype(np.float64)


def homography_deviation(h: np.ndarray, width: int, height: int) -> float:
    """Mean displacement of a grid of image points under ``h``, as a share of the diagonal."""
    pts = _grid(width, height)
    moved = cv2.perspectiveTransform(pts[None], h)[0]
    return float(np.linalg.norm(moved - pts, axis=1).mean() / np.hypot(width, height))


RANSAC_METHODS = {"usac": cv2.USAC_DEFAULT, "ransac": cv2.RANSAC, "magsac": cv2.USAC_MAGSAC}


VERIFY_DEFAULTS: dict[str, Any] = {"ratio": 0.8, "ransac_px": 4.0, "min_matches": 8, "method": "usac"}


def verify_pair(night: Features, day: Features, **conf: Any) -> Verification:
    """Ratio-test matches, then a RANSAC homography from the day frame onto the night frame
    (``conf``: the keys of :data:`VERIFY_DEFAULTS`).

    ``ransac_px`` is the reprojection threshold in working-image pixels (scaled to the
    originals). ``method``: ``usac`` (OpenCV's USAC RANSAC with local optimisation; about 100x
    faster than the classic loop on the low inlier ratios of night/day pairs, which run
    it to its iteration limit), ``ransac`` (classic) or ``magsac``. Returns zero inliers when
    no homography can be fitted.
    """
    c = checks.with_defaults(VERIFY_DEFAULTS, conf, "pairing verification")
    ratio, ransac_px, min_matches, method = c["ratio"], c["ransac_px"], c["min_matches"], c["method"]
    day_pts, night_pts = ratio_matches(night, day, ratio)
    if len(day_pts) < max(4, int(min_matches)):
        return Verification(0, len(day_pts), None, float("inf"), float("inf"))
    thresh = float(ransac_px) / max(night.scale, 1e-9)
    if method not in RANSAC_METHODS:
        raise ValueError(f"RANSAC method {method!r}: expected one of {sorted(RANSAC_METHODS)}")
    h, mask = cv2.findHomography(
        day_pts, night_pts, RANSAC_METHODS[method], thresh, maxIters=2000, confidence=0.995
    )
    if h is None or mask is None or not np.isfinite(h).all():
        return Verification(0, len(day_pts), None, float("inf"), float("inf"))
    inl = mask.ravel().astype(bool)
    if inl.sum() >= 4:  # least-squares refit on the inliers: USAC returns its minimal-sample model
        refined, _ = cv2.findHomography(day_pts[inl], night_pts[inl], 0)
        if refined is not None and np.isfinite(refined).all():
            h = refined
    diag = float(np.hypot(night.width, night.height))
    flow = (
        float(np.median(np.linalg.norm(night_pts[inl] - day_pts[inl], axis=1)) / diag)
        if inl.any()
        else float("inf")
    )
    return Verification(
        int(inl.sum()),
        len(day_pts),
        h / h[2, 2] if h[2, 2] else h,
        flow,
        homography_deviation(h, night.width, night.height),
    )
