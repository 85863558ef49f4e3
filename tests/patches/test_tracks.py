"""Object identity across frames and triangulation."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from night_pipeline.patches.tracks import link_tracks, triangulate_rays


def test_two_signs_keep_their_identity_while_approached():
    rows = []
    for seq in range(6):
        grow = 1 + 0.15 * seq
        for name, (cx, cy) in {"a": (400 + 8 * seq, 200), "b": (150 - 6 * seq, 210)}.items():
            half = 10 * grow
            rows.append({"traversal": "night_1", "seq": seq, "class": "traffic_sign", "truth": name,
                         "x0": cx - half, "x1": cx + half, "y0": cy - half, "y1": cy + half})
    rows.append({"traversal": "night_1", "seq": 3, "class": "street_lamp", "truth": "lamp",
                 "x0": 400, "x1": 410, "y0": 100, "y1": 200})
    det = pd.DataFrame(rows).sample(frac=1.0, random_state=0)
    det["track"] = link_tracks(det)
    for _, group in det.groupby("truth"):
        assert group["track"].nunique() == 1
    assert det["track"].nunique() == 3


def test_a_gap_longer_than_allowed_starts_a_new_track():
    det = pd.DataFrame([
        {"traversal": "t", "seq": s, "class": "traffic_sign", "x0": 100, "x1": 120, "y0": 100, "y1": 120}
        for s in (0, 1, 6, 7)])
    tracks = link_tracks(det, max_gap=2)
    assert tracks.iloc[0] == tracks.iloc[1] != tracks.iloc[2] == tracks.iloc[3]


def test_triangulation_recovers_a_known_point():
    point = np.array([12.0, -3.0, 6.5])
    origins = np.array([[0.0, 0, 1.4], [1.0, 0.05, 1.4], [2.0, 0.1, 1.4], [3.1, 0.1, 1.4]])
    rng = np.random.default_rng(1)
    directions = point - origins + rng.normal(0, 1e-3, origins.shape)
    x, rms = triangulate_rays(origins, directions)
    assert x == pytest.approx(point, abs=0.05)
    assert rms < 0.05
    with pytest.raises(ValueError, match="parallel"):
        triangulate_rays(origins[:2], np.array([[1.0, 0, 0], [1.0, 0, 0]]))
