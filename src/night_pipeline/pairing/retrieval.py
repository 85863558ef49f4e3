"""Image retrieval without GPS: a weight-free global descriptor and cosine similarity.

The descriptor is a HOG (histograms of oriented gradients, Dalal & Triggs; the layout and
L2-Hys block normalisation of ``skimage.feature.hog``, vectorised here because scikit-image's
Python block loop cost ~6 ms a frame, more than the rest of the pairing) of the small,
contrast-normalised frame: gradients survive the change from day to night better than
intensities do, and a coarse grid keeps the layout of the street (facades, road edges)
while tolerating small viewpoint changes. No learned weights are involved.
"""

from __future__ import annotations

import cv2
import numpy as np

from night_pipeline.pairing.features import normalise


def hog(img: np.ndarray, *, cell: int = 8, bins: int = 9) -> np.ndarray:
    """HOG of an 8-bit image: unsigned orientations in ``bins`` bins, ``cell`` x ``cell`` cells,
    2 x 2-cell blocks normalised with L2-Hys (as ``skimage.feature.hog``), flattened."""
    g = img.astype(np.float32)
    gx, gy = np.zeros_like(g), np.zeros_like(g)
    gx[:, 1:-1] = g[:, 2:] - g[:, :-2]
    gy[1:-1, :] = g[2:, :] - g[:-2, :]
    rows, cols = g.shape[0] // cell, g.shape[1] // cell
    if rows < 2 or cols < 2:
        raise ValueError(f"image of {g.shape[1]}x{g.shape[0]} is too small for HOG cells of {cell} px")
    mag = np.hypot(gx, gy)[: rows * cell, : cols * cell]
    ang = np.rad2deg(np.arctan2(gy, gx))[: rows * cell, : cols * cell] % 180.0
    idx = np.minimum((ang * (bins / 180.0)).astype(np.int64), bins - 1)
    r = np.arange(rows * cell) // cell
    c = np.arange(cols * cell) // cell
    flat = ((r[:, None] * cols + c[None, :]) * bins + idx).ravel()
    hist = np.bincount(flat, weights=mag.ravel(), minlength=rows * cols * bins)
    hist = hist.reshape(rows, cols, bins) / float(cell * cell)
    blocks = np.stack([hist[:-1, :-1], hist[:-1, 1:], hist[1:, :-1], hist[1:, 1:]], axis=2)
    blocks = blocks.reshape(rows - 1, cols - 1, 4 * bins)
    eps = 1e-5
    blocks = blocks / np.sqrt((blocks ** 2).sum(-1, keepdims=True) + eps ** 2)
    blocks = np.minimum(blocks, 0.2)
    blocks = blocks / np.sqrt((blocks ** 2).sum(-1, keepdims=True) + eps ** 2)
    return blocks.ravel().astype(np.float32)


def global_descriptor(img: np.ndarray, *, size: tuple[int, int] = (128, 96), cells: int = 8,
                      orientations: int = 9, work_side: int = 640) -> np.ndarray:
    """L2-normalised HOG of the CLAHE-normalised frame resized to ``size`` (width, height).

    CLAHE runs on the frame scaled down to ``work_side`` (as for ORB), so large frames cost
    little more than small ones."""
    work, _ = normalise(img, max_side=work_side)
    small = cv2.resize(work, tuple(int(s) for s in size), interpolation=cv2.INTER_AREA)
    d = hog(small, cell=int(cells), bins=int(orientations))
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
