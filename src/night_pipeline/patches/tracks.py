"""Object identity across consecutive frames, and 3-D positions of objects from several views.

A detector gives boxes frame by frame; a physical sign seen in consecutive frames must keep
one identity so that splits hold out places and evaluation can group by sign. Tracks are
linked by optimal assignment of box centres between consecutive frames of one traversal,
gated by the boxes' size (objects grow and drift outwards as the camera approaches them).
"""

from __future__ import annotations

import numpy as np
import pandas as pd


def link_tracks(detections: pd.DataFrame, max_gap: int = 2, gate: float = 1.5,
                min_gate_px: float = 12.0) -> pd.Series:
    """Track id (``"<traversal>:<class>:<n>"``) for every detection.

    ``detections`` has columns ``traversal``, ``seq`` (frame order), ``class``, ``x0, y0, x1,
    y1``. A detection joins the track whose last box centre is within ``gate`` box diagonals
    (at least ``min_gate_px``), seen at most ``max_gap`` frames earlier.
    """
    from scipy.optimize import linear_sum_assignment

    ids = pd.Series(index=detections.index, dtype=object)
    for (trav, cls), group in detections.groupby(["traversal", "class"], sort=True):
        open_tracks: list[dict] = []
        n = 0
        for seq, frame in group.groupby("seq", sort=True):
            open_tracks = [t for t in open_tracks if seq - t["seq"] <= max_gap]
            centres = np.column_stack([(frame.x0 + frame.x1) / 2, (frame.y0 + frame.y1) / 2])
            diag = np.hypot(frame.x1 - frame.x0, frame.y1 - frame.y0).to_numpy()
            assigned = np.full(len(frame), -1)
            if open_tracks:
                last = np.array([t["centre"] for t in open_tracks])
                cost = np.linalg.norm(centres[:, None] - last[None], axis=2)
                limit = np.maximum(gate * np.maximum(diag[:, None], [t["diag"] for t in open_tracks]),
                                   min_gate_px)
                cost = np.where(cost <= limit, cost, 1e9)
                rows, cols = linear_sum_assignment(cost)
                for r, c in zip(rows, cols, strict=True):
                    if cost[r, c] < 1e9:
                        assigned[r] = c
            for i, idx in enumerate(frame.index):
                if assigned[i] >= 0:
                    track = open_tracks[assigned[i]]
                else:
                    track = {"id": f"{trav}:{cls}:{n}"}
                    n += 1
                    open_tracks.append(track)
                track.update(centre=centres[i], diag=diag[i], seq=seq)
                ids[idx] = track["id"]
    return ids


def triangulate_rays(origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares point closest to a set of rays, and the RMS distance of the rays to it.

    Solves ``sum_i (I - d_i d_i^T) (X - o_i) = 0``; needs at least two non-parallel rays.
    """
    o = np.asarray(origins, float)
    d = np.asarray(directions, float)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    projectors = np.eye(3)[None] - d[:, :, None] * d[:, None, :]
    a = projectors.sum(0)
    b = np.einsum("nij,nj->i", projectors, o)
    if np.linalg.cond(a) > 1e8:
        raise ValueError("the rays are (nearly) parallel: the baseline is too short to triangulate")
    x = np.linalg.solve(a, b)
    residual = np.einsum("nij,nj->ni", projectors, x - o)
    return x, float(np.sqrt(np.mean(np.sum(residual ** 2, axis=1))))
