"""Descriptor matching (mutual nearest neighbours with Lowe's ratio test, or the learned matcher a
feature configuration names) and the epipolar check of matches between two images of known pose
(hloc's ``triangulation.geometric_verification``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from night_pipeline.mapping.features import LocalFeatures, matcher_of


def distance_matrix(desc0: np.ndarray, desc1: np.ndarray) -> np.ndarray:
    """Squared L2 distances of float descriptors, Hamming distances of binary (uint8) ones."""
    if desc0.dtype == np.uint8 and desc1.dtype == np.uint8:
        # Hamming distance as |a| + |b| - 2 a.b over the bits: one matrix product
        a = np.unpackbits(desc0, axis=1).astype(np.float32)
        b = np.unpackbits(desc1, axis=1).astype(np.float32)
        return a.sum(1)[:, None] + b.sum(1)[None, :] - 2.0 * (a @ b.T)
    a, b = np.asarray(desc0, np.float32), np.asarray(desc1, np.float32)
    sq = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * (a @ b.T)
    return np.maximum(sq, 0.0, out=sq)


def match_descriptors(
    desc0: np.ndarray, desc1: np.ndarray, *, ratio: float = 0.8, mutual: bool = True
) -> np.ndarray:
    """``(M, 2)`` indices ``(i0, i1)`` of matches: the nearest neighbour of ``i0`` in ``desc1``,
    kept when it is closer than ``ratio`` times the second nearest and, with ``mutual``, when
    ``i0`` is also the nearest neighbour of ``i1``."""
    if len(desc0) == 0 or len(desc1) == 0:
        return np.empty((0, 2), np.int64)
    dist = distance_matrix(desc0, desc1)
    rows = np.arange(len(desc0))
    best = dist.argmin(1)
    keep = np.ones(len(desc0), bool)
    if mutual:
        keep &= dist.argmin(0)[best] == rows
    if ratio < 1.0 and dist.shape[1] > 1:
        best_d = dist[rows, best].copy()
        dist[rows, best] = np.inf
        second = dist.min(1)
        # squared L2 distances compare with the squared ratio; Hamming distances with the ratio
        r = ratio if desc0.dtype == np.uint8 else ratio * ratio
        keep &= best_d < r * second
    return np.stack([rows[keep], best[keep]], axis=1).astype(np.int64)


def match_features(
    features0: LocalFeatures, features1: LocalFeatures, conf: str | dict, **nn: Any
) -> np.ndarray:
    """``(M, 2)`` indices of matches between two images' features of configuration ``conf``: with
    the matcher it names (LightGlue), else :func:`match_descriptors` with ``nn`` (``ratio``,
    ``mutual``)."""
    matcher = matcher_of(conf)
    if matcher["name"] == "lightglue":
        from night_pipeline.mapping.learned import match_lightglue

        return match_lightglue(features0, features1, matcher)
    return match_descriptors(features0.descriptors, features1.descriptors, **nn)


def fundamental_from_poses(
    K0: np.ndarray, K1: np.ndarray, cam0_from_world: np.ndarray, cam1_from_world: np.ndarray
) -> np.ndarray:
    """The fundamental matrix mapping pixels of image 0 to epipolar lines of image 1, from 3x4
    ``[R | t]`` world-to-camera poses."""
    R0, t0 = cam0_from_world[:, :3], cam0_from_world[:, 3]
    R1, t1 = cam1_from_world[:, :3], cam1_from_world[:, 3]
    R = R1 @ R0.T
    t = t1 - R @ t0
    tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    return np.linalg.inv(K1).T @ tx @ R @ np.linalg.inv(K0)


def epipolar_errors(F: np.ndarray, pts0: np.ndarray, pts1: np.ndarray) -> np.ndarray:
    """Symmetric point-to-epipolar-line distance (pixels) of each correspondence."""
    h0 = np.c_[pts0, np.ones(len(pts0))]
    h1 = np.c_[pts1, np.ones(len(pts1))]
    l1 = h0 @ F.T  # lines in image 1
    l0 = h1 @ F  # lines in image 0
    num = np.abs((h1 * l1).sum(1))
    d1 = num / np.maximum(np.hypot(l1[:, 0], l1[:, 1]), 1e-12)
    d0 = num / np.maximum(np.hypot(l0[:, 0], l0[:, 1]), 1e-12)
    return np.maximum(d0, d1)
