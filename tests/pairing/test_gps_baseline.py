"""The GPS-only baseline on a constructed trajectory: the day frame with the nearest fix."""

import numpy as np
import pandas as pd
import pytest

from night_pipeline.pairing.pairing import gps_baseline

METRE = 1 / 111_320  # degrees of latitude per metre


def _frames(prefix, north_m, valid=None):
    n = len(north_m)
    return pd.DataFrame(
        {
            "frame_id": [f"{prefix}{i}" for i in range(n)],
            "latitude": 44.0 + np.asarray(north_m) * METRE,
            "longitude": np.full(n, -96.0),
            "gps_valid": np.ones(n, bool) if valid is None else np.asarray(valid),
        }
    )


def test_each_night_fix_gets_the_nearest_day_fix():
    day = _frames("d", [0.0, 10.0, 20.0, 30.0, 40.0])
    night = _frames("n", [31.0, 2.0, 19.0, 44.0, 16.0, 0.0], valid=[True, True, True, True, True, False])
    out = gps_baseline(night, day)
    assert out["day_frame_id"].tolist() == ["d3", "d0", "d2", "d4", "d2", None]
    assert out["gps_distance_m"].iloc[:5].to_numpy() == pytest.approx([1, 2, 1, 4, 4], abs=0.05)
    assert np.isnan(out["gps_distance_m"].iloc[5])


def test_day_frames_without_a_valid_fix_are_never_chosen():
    day = _frames("d", [0.0, 10.0, 20.0], valid=[True, False, True])
    out = gps_baseline(_frames("n", [9.0, 12.0]), day)
    assert out["day_frame_id"].tolist() == ["d0", "d2"]
