"""ORB match counts between a converted patch (or frame) and its true day counterpart.

The thesis's Table 3 counts "ORB matching points" without saying how. Raw matcher output
over-counts: a cross-checked brute-force matcher pairs every keypoint with *something*, so two
unrelated patches already give many matches. Three counts are reported side by side:

* ``thesis_matches`` — our reconstruction of the thesis's count (labelled as such): ORB
  keypoints and cross-checked Hamming brute-force matches, nothing else;
* ``aligned_matches`` — matches consistent with the known alignment: the pairs are
  pixel-aligned, so a true match lands within ``tolerance_px`` of the same position;
* ``ransac_inliers`` — inliers of a RANSAC homography among the raw matches.

:func:`count_local_matches` gives the same three counts for a ``mapping.features``
configuration (ALIKED or DISK + LightGlue, SIFT, ...) with its own extractor and matcher, so the
learned features' counts sit beside the thesis's ORB counts, verified the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from night_pipeline import checks
from night_pipeline.mapping.features import LocalFeatures

# OpenCV's ORB defaults: a 31-px border and 31-px patch leave only the centre of a 128-px patch
OPENCV_DEFAULT_ORB = {
    "nfeatures": 500,
    "scaleFactor": 1.2,
    "nlevels": 8,
    "edgeThreshold": 31,
    "patchSize": 31,
    "fastThreshold": 20,
}


@dataclass(frozen=True)
class MatchCounts:
    keypoints_query: int
    keypoints_reference: int
    thesis_matches: int
    aligned_matches: int
    ransac_inliers: int | None  # None: not asked for (no RANSAC threshold)


def make_orb(settings: dict) -> cv2.ORB:
    """An ORB detector from a dict of ``cv2.ORB_create`` keyword arguments."""
    known = {
        "nfeatures",
        "scaleFactor",
        "nlevels",
        "edgeThreshold",
        "firstLevel",
        "WTA_K",
        "patchSize",
        "fastThreshold",
    }
    unknown = set(settings) - known
    if unknown:
        raise ValueError(f"unknown ORB setting(s) {sorted(unknown)}; known: {sorted(known)}")
    return cv2.ORB_create(**settings)


Features = tuple[np.ndarray, np.ndarray | None]  # keypoint positions (N, 2), descriptors


def detect(image: np.ndarray, orb: cv2.ORB) -> Features:
    """ORB keypoint positions and descriptors of an image (computed once, reused per pair)."""
    kps, desc = orb.detectAndCompute(np.ascontiguousarray(image), None)
    return np.float32([k.pt for k in kps]).reshape(-1, 2), desc


def count_feature_matches(
    fq: Features,
    fr: Features,
    tolerance_px: float = 3.0,
    ransac_threshold_px: float | None = 3.0,
    offset: tuple[float, float] = (0.0, 0.0),
) -> MatchCounts:
    """Match counts between the features of a query and of a reference image (see module doc);
    ``ransac_threshold_px=None`` leaves the homography out (``ransac_inliers`` None: RANSAC is
    the larger part of ORB's counting, not worth paying for a count no table reads)."""
    (pq_all, dq), (pr_all, dr) = fq, fr
    nq, nr = len(pq_all), len(pr_all)
    no_inliers = None if ransac_threshold_px is None else 0
    if dq is None or dr is None or nq == 0 or nr == 0:
        return MatchCounts(nq, nr, 0, 0, no_inliers)
    matches = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(dq, dr)
    if not matches:
        return MatchCounts(nq, nr, 0, 0, no_inliers)
    pq = pq_all[[m.queryIdx for m in matches]]
    pr = pr_all[[m.trainIdx for m in matches]]
    return MatchCounts(nq, nr, len(matches), *_verified(pq, pr, tolerance_px, ransac_threshold_px, offset))


def _verified(
    pq: np.ndarray, pr: np.ndarray, tolerance_px: float, ransac_threshold_px: float | None, offset=(0.0, 0.0)
) -> tuple[int, int | None]:
    """Of matched positions ``pq`` -> ``pr``: how many land within ``tolerance_px`` of the same
    position (after ``offset``), and how many are inliers of a RANSAC homography (None without a
    threshold)."""
    aligned = int((np.linalg.norm(pq + np.float32(offset) - pr, axis=1) <= tolerance_px).sum())
    if ransac_threshold_px is None:
        return aligned, None
    inliers = 0
    if len(pq) >= 4:
        _, mask = cv2.findHomography(pq, pr, cv2.RANSAC, ransac_threshold_px)
        inliers = int(mask.sum()) if mask is not None else 0
    return aligned, inliers


def count_local_matches(
    fq: LocalFeatures,
    fr: LocalFeatures,
    conf: str | dict,
    tolerance_px: float = 3.0,
    ransac_threshold_px: float = 3.0,
) -> MatchCounts:
    """:func:`count_feature_matches` of pixel-aligned images for features of a
    ``mapping.features`` configuration ``conf`` (``mapping.features.extract``), matched by the
    matcher it names (``mapping.matching.match_features``: LightGlue for the learned ones):
    ``thesis_matches`` is then the matcher's own output, verified by alignment and by a RANSAC
    homography as ORB's is."""
    from night_pipeline.mapping.matching import match_features

    nq, nr = len(fq), len(fr)
    if nq == 0 or nr == 0:
        return MatchCounts(nq, nr, 0, 0, 0)
    m = match_features(fq, fr, conf)
    pq = np.asarray(fq.points, np.float32)[m[:, 0]].reshape(-1, 2)
    pr = np.asarray(fr.points, np.float32)[m[:, 1]].reshape(-1, 2)
    return MatchCounts(nq, nr, len(m), *_verified(pq, pr, tolerance_px, ransac_threshold_px))


def keep_inside(features: LocalFeatures, mask: np.ndarray) -> LocalFeatures:
    """The features whose keypoint (rounded to its pixel) lies where ``mask`` is true."""
    if not len(features):
        return features
    h, w = mask.shape
    x = np.clip(np.rint(features.points[:, 0]).astype(int), 0, w - 1)
    y = np.clip(np.rint(features.points[:, 1]).astype(int), 0, h - 1)
    keep = mask[y, x]
    return LocalFeatures(features.points[keep], features.descriptors[keep], features.image_size)


def count_matches(
    query: np.ndarray,
    reference: np.ndarray,
    orb: cv2.ORB,
    offset: tuple[float, float] = (0.0, 0.0),
    **thresholds: float,
) -> MatchCounts:
    """Match counts between ``query`` (a converted image) and ``reference`` (the day image).

    ``offset`` is where a query pixel lands in the reference when they are aligned (zero for
    pixel-aligned pairs); ``thresholds``: ``tolerance_px`` (3) of an aligned match and
    ``ransac_threshold_px`` (3) of the homography's inliers.
    """
    t = checks.with_defaults({"tolerance_px": 3.0, "ransac_threshold_px": 3.0}, thresholds, "match counting")
    return count_feature_matches(
        detect(query, orb), detect(reference, orb), t["tolerance_px"], t["ransac_threshold_px"], offset
    )


def image_quality(query: np.ndarray, reference: np.ndarray, data_range: float = 255.0) -> dict[str, float]:
    """SSIM and PSNR with an explicit data range (scikit-image), and mean absolute error."""
    from skimage.metrics import peak_signal_noise_ratio, structural_similarity

    q = np.asarray(query, np.float64)
    r = np.asarray(reference, np.float64)
    if q.shape != r.shape:
        raise ValueError(f"images of different shapes {q.shape} and {r.shape}")
    win = min(7, *[s if s % 2 else s - 1 for s in q.shape[:2]])
    ssim = structural_similarity(
        q, r, data_range=data_range, win_size=win, channel_axis=-1 if q.ndim == 3 else None
    )
    with np.errstate(divide="ignore"):
        psnr = peak_signal_noise_ratio(r, q, data_range=data_range)
    return {"ssim": float(ssim), "psnr": float(min(psnr, 100.0)), "mae": float(np.abs(q - r).mean())}


def draw_matches(query: np.ndarray, reference: np.ndarray, orb: cv2.ORB, tolerance_px: float) -> np.ndarray:
    """The query and reference side by side with the alignment-consistent matches drawn."""
    kq, dq = orb.detectAndCompute(np.ascontiguousarray(query), None)
    kr, dr = orb.detectAndCompute(np.ascontiguousarray(reference), None)
    good = []
    if dq is not None and dr is not None:
        for m in cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(dq, dr):
            if np.hypot(*np.subtract(kq[m.queryIdx].pt, kr[m.trainIdx].pt)) <= tolerance_px:
                good.append(m)
    return cv2.drawMatches(
        query,
        kq,
        reference,
        kr,
        good,
        None,
        matchColor=(0, 255, 0),
        singlePointColor=(255, 0, 0),
        flags=cv2.DrawMatchesFlags_DEFAULT,
    )
