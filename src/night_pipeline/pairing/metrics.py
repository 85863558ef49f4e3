"""Pairing metrics: counts per status, GPS distances, accuracy against the synthetic truth."""

from __future__ import annotations

import numpy as np
import pandas as pd

from night_pipeline.geometry import quaternion_to_rotation, rotation_angle_deg

POSE = ["x", "y", "z", "qw", "qx", "qy", "qz"]


def correct_share(pairs: pd.DataFrame, truth: pd.DataFrame, day: pd.DataFrame, *, max_distance_m: float,
                  max_angle_deg: float) -> dict:
    """Share of the truth's night frames whose chosen day frame lies within ``max_distance_m``
    and ``max_angle_deg`` of the true nearest day frame (poses from the ``frame_index``; an
    unpaired night frame counts as wrong; without day poses only the true frame counts)."""
    poses = day.set_index("frame_id")[POSE]
    chosen = pairs.set_index("night_frame_id")["day_frame_id"]
    hits = []
    for row in truth.itertuples(index=False):
        pick = chosen.get(row.night_frame_id)
        if pick is None or (isinstance(pick, float) and np.isnan(pick)) or pick not in poses.index:
            hits.append(False)
            continue
        if pick == row.day_frame_id:
            hits.append(True)
            continue
        a, b = poses.loc[pick].to_numpy(float), poses.loc[row.day_frame_id].to_numpy(float) \
            if row.day_frame_id in poses.index else np.full(7, np.nan)
        if not (np.isfinite(a).all() and np.isfinite(b).all()):
            hits.append(False)
            continue
        dist = float(np.linalg.norm(a[:3] - b[:3]))
        angle = rotation_angle_deg(quaternion_to_rotation(a[3:]), quaternion_to_rotation(b[3:]))
        hits.append(dist <= max_distance_m and angle <= max_angle_deg)
    return {"share": float(np.mean(hits)) if hits else float("nan"), "evaluated": len(hits),
            "correct": int(np.sum(hits))}


def summarise(pairs: pd.DataFrame) -> dict:
    """Counts per status and the median GPS distance of the paired frames."""
    counts = pairs["status"].value_counts().to_dict()
    dist = pairs["gps_distance_m"].to_numpy(float)
    dist = dist[np.isfinite(dist)]
    return {"night_frames": len(pairs),
            "status": {s: int(counts.get(s, 0)) for s in ("verified", "unverified", "unpaired")},
            "median_gps_distance_m": float(np.median(dist)) if dist.size else None,
            "median_inliers_verified": float(pairs.loc[pairs["status"] == "verified", "inliers"].median())
            if (pairs["status"] == "verified").any() else None}
