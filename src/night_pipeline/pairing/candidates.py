"""Candidate day frames from GPS: fixes projected to metres, a KD-tree, heading agreement."""

from __future__ import annotations

import numpy as np

from night_pipeline.geometry import geodetic_to_enu


def fixes_to_metres(lat, lon, origin: tuple[float, float]) -> np.ndarray:
    """``(N, 2)`` east/north metres of GPS fixes around ``origin = (lat, lon)``."""
    east, north = geodetic_to_enu(np.asarray(lat, float), np.asarray(lon, float), *origin)
    return np.column_stack([east, north])


def heading_difference_deg(a, b) -> np.ndarray:
    """Absolute compass difference in degrees (0..180); NaN where a heading is unknown."""
    d = np.abs((np.asarray(a, float) - np.asarray(b, float) + 180.0) % 360.0 - 180.0)
    return d


class GpsIndex:
    """Spatial index of the reference day frames' fixes (metres)."""

    def __init__(self, day_xy: np.ndarray, day_heading: np.ndarray | None = None):
        self.xy = np.asarray(day_xy, float)
        self.heading = None if day_heading is None else np.asarray(day_heading, float)
        from scipy.spatial import cKDTree

        self.tree = cKDTree(self.xy) if len(self.xy) else None

    def nearest(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Index and distance of the nearest day fix for each ``(M, 2)`` query point."""
        if self.tree is None:
            return np.full(len(xy), -1), np.full(len(xy), np.inf)
        dist, idx = self.tree.query(np.asarray(xy, float), k=1)
        return np.asarray(idx), np.asarray(dist)

    def candidates(self, xy, heading: float = np.nan, *, radius_m: float, max_candidates: int,
                   max_heading_diff_deg: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Day frames within ``radius_m`` of one fix, nearest first, at most ``max_candidates``,
        dropping those whose heading differs by more than ``max_heading_diff_deg`` (when both
        headings are known). Returns indices and distances."""
        if self.tree is None:
            return np.empty(0, int), np.empty(0)
        idx = np.asarray(self.tree.query_ball_point(np.asarray(xy, float), r=float(radius_m)), int)
        if idx.size == 0:
            return idx, np.empty(0)
        dist = np.linalg.norm(self.xy[idx] - xy, axis=1)
        if max_heading_diff_deg is not None and self.heading is not None and np.isfinite(heading):
            diff = heading_difference_deg(self.heading[idx], heading)
            keep = ~(diff > float(max_heading_diff_deg))  # unknown day heading: kept
            idx, dist = idx[keep], dist[keep]
        order = np.argsort(dist, kind="stable")[: int(max_candidates)]
        return idx[order], dist[order]
