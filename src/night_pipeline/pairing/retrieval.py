"""Image retrieval without GPS: a weight-free global descriptor and cosine similarity.

The descriptor is a HOG (histograms of gradient orientations, scikit-image) of the small,
contrast-normalised frame: gradients survive the change from day to night better than
intensities do, and a coarse grid keeps the layout of the street (facades, road edges)
while tolerating small viewpoint changes. No learned weights are involved.
"""

from __future__ import annotations

import cv2
import numpy as np
from skimage.feature import hog

from night_pipeline.pairing.features import normalise


def global_descriptor(img: np.ndarray, *, size: tuple[int, int] = (128, 96), cells: int = 8,
                      orientations: int = 9, work_side: int = 640) -> np.ndarray:
    """L2-normalised HOG of the CLAHE-normalised frame resized to ``size`` (width, height).

    CLAHE runs on the frame scaled down to ``work_side`` (as for ORB), so large frames cost
    little more than small ones."""
    work, _ = normalise(img, max_side=work_side)
    small = cv2.resize(work, tuple(int(s) for s in size), interpolation=cv2.INTER_AREA)
    d = hog(small, orientations=int(orientations), pixels_per_cell=(int(cells), int(cells)),
            cells_per_block=(2, 2), block_norm="L2-Hys", feature_vector=True).astype(np.float32)
    d -= d.mean()
    n = float(np.linalg.norm(d))
    return d / n if n > 0 else d


def top_k(query: np.ndarray, database: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices and cosine similarities of the ``k`` most similar database rows, best first."""
    if len(database) == 0:
        return np.empty(0, int), np.empty(0)
    sims = np.asarray(database, np.float32) @ np.asarray(query, np.float32)
    k = min(int(k), len(sims))
    idx = np.argpartition(-sims, k - 1)[:k]
    idx = idx[np.argsort(-sims[idx], kind="stable")]
    return idx, sims[idx]
