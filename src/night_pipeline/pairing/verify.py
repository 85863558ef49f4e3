"""Image verification of a day/night candidate pair: matches, then a RANSAC homography.

The matches are ORB's on the CLAHE working image with Lowe's ratio test (``orb_clahe``, the
pairing's own features, :mod:`night_pipeline.pairing.features`), or those of a feature
configuration of ``night_pipeline.mapping.features.CONFS`` (``pairing.verify.features``): its
extractor and its matcher (LightGlue for ``aliked_lightglue`` and ``disk_lightglue``, mutual
nearest neighbours with the ratio test otherwise), the same as the maps'. On the real Aachen
sample (a night frame against three day frames of its shop front) ORB on CLAHE finds 7–9
homography inliers and ALIKED + LightGlue 74–216 (``tests/pairing/test_pairing_verify_features.py``).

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
from night_pipeline.pairing.features import extract as extract_orb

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


# pairing's own verification features: ORB on the CLAHE-normalised working image
ORB_CLAHE = "orb_clahe"


@dataclass(frozen=True)
class ConfFeatures(Features):
    """Features of a ``mapping.features`` configuration (``conf``, resolved), in the frame's own
    pixel coordinates; ``scale``: the configuration's working image over the frame (learned
    extractors resize the frame to ``resize_max``), so that ``ransac_px`` means the same there."""

    conf: Any = None


def verification_conf(features: str | dict | None) -> str | dict:
    """``pairing.verify.features`` checked: :data:`ORB_CLAHE` (also for null), or a configuration of
    ``mapping.features`` (a name of ``CONFS`` or a dict with ``base``), resolved."""
    if features is None or features == ORB_CLAHE:
        return ORB_CLAHE
    from night_pipeline.mapping.features import resolve_conf

    try:
        return resolve_conf(features)
    except ValueError as exc:
        raise ValueError(
            f"pairing.verify.features: {exc} (or {ORB_CLAHE!r}: pairing's ORB on CLAHE frames)"
        ) from exc


def verification_features(img: np.ndarray, features: str | dict, **orb: Any) -> Features:
    """The features a verification matches: pairing's ORB on the CLAHE working image
    (``features`` = :data:`ORB_CLAHE`; ``orb``: the keys of ``ORB_DEFAULTS``), else those of the
    configuration ``features`` (:func:`verification_conf`) on the frame as it is."""
    if features == ORB_CLAHE:
        return extract_orb(img, **orb)
    from night_pipeline.mapping.features import extract

    conf = verification_conf(features)
    f = extract(img, conf)
    h, w = np.asarray(img).shape[:2]
    resize = conf.get("resize_max")
    scale = min(1.0, float(resize) / max(h, w)) if resize else 1.0
    return ConfFeatures(f.points, f.descriptors, int(w), int(h), scale, conf)


def ratio_matches(night: Features, day: Features, ratio: float) -> tuple[np.ndarray, np.ndarray]:
    """Day and night points of the matches: Lowe's ratio test on Hamming distances (ORB), or the
    matcher of the features' configuration (:class:`ConfFeatures`: LightGlue, or mutual nearest
    neighbours with the ratio test)."""
    if isinstance(night, ConfFeatures) or isinstance(day, ConfFeatures):
        return _conf_matches(night, day, ratio)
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


def _conf_matches(night: Features, day: Features, ratio: float) -> tuple[np.ndarray, np.ndarray]:
    from night_pipeline.mapping.features import LocalFeatures, check_matchable
    from night_pipeline.mapping.matching import match_features

    if not (isinstance(night, ConfFeatures) and isinstance(day, ConfFeatures)):
        raise ValueError("pairing: ORB features cannot be matched with a feature configuration's")
    check_matchable(night.conf, day.conf, "a pairing's night frame")
    n, d = (LocalFeatures(f.points, f.descriptors, (f.width, f.height)) for f in (night, day))
    m = match_features(n, d, night.conf, ratio=ratio, mutual=True)
    return day.points[m[:, 1]], night.points[m[:, 0]]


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
