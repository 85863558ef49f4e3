import numpy as np
import pandas as pd

from night_pipeline.pairing.metrics import correct_share, summarise


def _day():
    return pd.DataFrame({"frame_id": [f"d{i}" for i in range(6)], "x": np.arange(6.0), "y": 0.0, "z": 0.0,
                         "qw": 1.0, "qx": 0.0, "qy": 0.0, "qz": 0.0})


def test_share_counts_neighbours_within_distance_and_unpaired_as_wrong():
    nights = ["n0", "n1", "n2", "n3"]
    truth = pd.DataFrame({"night_frame_id": nights, "day_frame_id": ["d1", "d2", "d2", "d0"]})
    pairs = pd.DataFrame({"night_frame_id": nights, "day_frame_id": ["d1", "d4", "d5", None]})
    out = correct_share(pairs, truth, _day(), max_distance_m=2.0, max_angle_deg=10.0)
    assert out == {"share": 0.5, "evaluated": 4, "correct": 2}


def test_share_checks_the_angle_too():
    day = _day()
    day.loc[2, ["qw", "qz"]] = [np.cos(np.radians(10)), np.sin(np.radians(10))]  # 20 degrees of yaw
    truth = pd.DataFrame({"night_frame_id": ["n0"], "day_frame_id": ["d1"]})
    pairs = pd.DataFrame({"night_frame_id": ["n0"], "day_frame_id": ["d2"]})
    assert correct_share(pairs, truth, day, max_distance_m=2.0, max_angle_deg=10.0)["share"] == 0.0


def test_summary_counts_statuses():
    pairs = pd.DataFrame({"status": ["verified", "verified", "unpaired"],
                          "gps_distance_m": [1.0, 3.0, np.nan], "inliers": [20, 30, 0]})
    out = summarise(pairs)
    assert out["status"] == {"verified": 2, "unverified": 0, "unpaired": 1}
    assert out["median_gps_distance_m"] == 2.0 and out["median_inliers_verified"] == 25.0
