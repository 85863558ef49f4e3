import numpy as np

from night_pipeline.pairing.candidates import GpsIndex, fixes_to_metres, heading_difference_deg


def test_heading_difference_wraps_around_north():
    np.testing.assert_allclose(heading_difference_deg([350.0, 10.0, 90.0], [10.0, 350.0, 270.0]),
                               [20.0, 20.0, 180.0])


def test_fixes_to_metres_round_trip_scale():
    xy = fixes_to_metres([44.0, 44.0 + 1e-4], [-96.0, -96.0], (44.0, -96.0))
    assert abs(xy[1, 1] - 11.13) < 0.05 and abs(xy[1, 0]) < 1e-9


def test_candidates_within_radius_nearest_first_and_heading_filtered():
    day = np.column_stack([np.arange(10.0), np.zeros(10)])
    heading = np.zeros(10)
    heading[4] = 180.0
    index = GpsIndex(day, heading)
    idx, dist = index.candidates(np.array([4.2, 0.0]), 0.0, radius_m=2.5, max_candidates=10,
                                 max_heading_diff_deg=45.0)
    assert idx.tolist() == [5, 3, 6, 2]  # 4 points the other way
    assert np.all(np.diff(dist) >= 0)
    idx, _ = index.candidates(np.array([4.2, 0.0]), np.nan, radius_m=2.5, max_candidates=2,
                              max_heading_diff_deg=45.0)
    assert idx.tolist() == [4, 5]  # unknown heading: no filter; capped at 2


def test_nearest_fix():
    index = GpsIndex(np.array([[0.0, 0.0], [10.0, 0.0]]))
    idx, dist = index.nearest(np.array([[9.0, 1.0]]))
    assert idx.tolist() == [1] and np.isclose(dist[0], np.sqrt(2))
