"""Image pairs for the map from the reference poses (hloc's ``pairs_from_poses``)."""

from __future__ import annotations

from typing import Any

import numpy as np

from night_pipeline import checks


def viewing_angles_deg(rotations: np.ndarray, i: int, others: np.ndarray) -> np.ndarray:
    """Angles between the optical axis of camera ``i`` and those of ``others`` (``R_wc`` ``(N, 3, 3)``)."""
    axes = rotations[:, :, 2]
    cos = np.clip(axes[others] @ axes[i], -1.0, 1.0)
    return np.degrees(np.arccos(cos))


PAIR_DEFAULTS: dict[str, Any] = {
    "max_distance_m": 4.0,
    "max_angle_deg": 30.0,
    "max_pairs_per_frame": None,  # None: all
    "min_distance_m": 0.0,
}


def pairs_from_poses(centres: np.ndarray, rotations: np.ndarray, **conf: Any) -> list[tuple[int, int]]:
    """Pairs ``(i, j)``, ``i < j``, of cameras whose centres lie between ``min_distance_m`` and
    ``max_distance_m`` apart and whose optical axes differ by at most ``max_angle_deg``; each frame
    keeps its ``max_pairs_per_frame`` nearest partners. ``conf``: the keys of :data:`PAIR_DEFAULTS`."""
    from scipy.spatial import cKDTree

    c = checks.with_defaults(PAIR_DEFAULTS, conf, "mapping.build.pairs")
    max_distance_m, max_angle_deg = c["max_distance_m"], c["max_angle_deg"]
    max_pairs_per_frame, min_distance_m = c["max_pairs_per_frame"], c["min_distance_m"]

    if max_distance_m <= 0 or max_angle_deg <= 0:
        raise ValueError(
            f"mapping.pairs: max_distance_m ({max_distance_m}) and max_angle_deg "
            f"({max_angle_deg}) must be positive"
        )
    centres = np.asarray(centres, float)
    rotations = np.asarray(rotations, float)
    tree = cKDTree(centres)
    out: set[tuple[int, int]] = set()
    for i, found in enumerate(tree.query_ball_point(centres, r=float(max_distance_m))):
        others = np.array([j for j in found if j != i], int)
        if not len(others):
            continue
        dist = np.linalg.norm(centres[others] - centres[i], axis=1)
        keep = (dist >= min_distance_m) & (viewing_angles_deg(rotations, i, others) <= max_angle_deg)
        near, dist = others[keep], dist[keep]
        order = np.argsort(dist, kind="stable")
        if max_pairs_per_frame is not None:
            order = order[: int(max_pairs_per_frame)]
        out.update((min(i, int(j)), max(i, int(j))) for j in near[order])
    return sorted(out)
