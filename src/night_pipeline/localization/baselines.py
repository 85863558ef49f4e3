"""Baselines beside every pose-regression result.

* ``mean_pose``: every test frame gets the mean training pose (mean position; mean rotation as the
  principal eigenvector of ``sum q q^T``, which is blind to the sign of ``q``).
* nearest neighbour: every test frame gets the pose of the most similar training frame, similarity
  being the cosine of a tiny global descriptor (the frame shrunk to a few pixels, zero mean, unit norm).
"""

from __future__ import annotations

import cv2
import numpy as np

from night_pipeline.localization.errors import normalise_quaternions


def mean_quaternion(q: np.ndarray) -> np.ndarray:
    """Average rotation of ``(N, 4)`` quaternions (Markley et al. 2007), ``qw >= 0``."""
    q = normalise_quaternions(q)
    _, vecs = np.linalg.eigh(q.T @ q)
    return normalise_quaternions(vecs[:, -1])[0]


def mean_pose(train_poses: np.ndarray) -> np.ndarray:
    """The 7-d mean pose of ``(N, 7)`` training poses."""
    p = np.atleast_2d(np.asarray(train_poses, float))
    if not len(p):
        raise ValueError("mean pose of no training frames")
    return np.concatenate([p[:, :3].mean(0), mean_quaternion(p[:, 3:7])])


def global_descriptor(image: np.ndarray, size: tuple[int, int] = (16, 12)) -> np.ndarray:
    """The frame shrunk to ``size`` (width, height), all channels, zero mean and unit norm."""
    small = cv2.resize(
        np.asarray(image, np.float32), tuple(int(s) for s in size), interpolation=cv2.INTER_AREA
    )
    v = small.ravel().astype(np.float64)
    v -= v.mean()
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def nearest_neighbour(train_desc: np.ndarray, test_desc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the most similar training descriptor for every test descriptor, and the similarity."""
    sim = np.asarray(test_desc) @ np.asarray(train_desc).T
    best = sim.argmax(axis=1)
    return best, sim[np.arange(len(best)), best]
