"""Known answers for the map's matching and pairs (issue 34: mapping/matching.py's and pairs.py's
mutation survivors): Hamming and squared L2 distances by hand, the ratio and mutual tests at their
boundaries, the epipolar distance of a scaled fundamental matrix, the fundamental matrix against
one built from ``np.cross``, and the pairs' thresholds, ties and rounding."""

from __future__ import annotations

import numpy as np
import pytest

from night_pipeline.geometry import camera_rotation
from night_pipeline.mapping.matching import (
    distance_matrix,
    epipolar_errors,
    fundamental_from_poses,
    match_descriptors,
)
from night_pipeline.mapping.pairs import pairs_from_poses, viewing_angles_deg


def test_hamming_distances_are_counted_bit_by_bit_at_every_width():
    a = np.array([[0b11110000], [0xFF]], np.uint8)
    b = np.array([[0b00001111], [0b00000001], [0xFF]], np.uint8)
    assert distance_matrix(a, b).tolist() == [[8, 5, 4], [4, 7, 0]]
    # ORB's 32 bytes: 256 bits, more than uint8 arithmetic can count
    ones, zeros = np.full((1, 32), 0xFF, np.uint8), np.zeros((1, 32), np.uint8)
    assert distance_matrix(ones, np.vstack([ones, zeros])).tolist() == [[0, 256]]


def test_float_distances_are_squared_l2_whatever_the_input_types():
    a = np.array([[1.0, 2.0], [200.0, 0.0]], np.float64)
    b = np.array([[4, 6], [200, 0]], np.uint8)  # integer descriptors beside float ones: values, not bits
    expected = [[25.0, 199.0**2 + 4.0], [196.0**2 + 36.0, 0.0]]
    assert np.allclose(distance_matrix(a, b), expected)
    assert np.allclose(distance_matrix(b, a), np.array(expected).T)
    same = np.array([[0.3, 0.4]], np.float32)
    assert distance_matrix(same, same).tolist() == [[0.0]]


def _unit(rows) -> np.ndarray:
    return np.asarray(rows, np.float32)


def test_the_default_ratio_and_mutual_tests_drop_what_they_should():
    # query 0's best (distance^2 1.0) against its second (1.2): a ratio of 0.91 > 0.8, dropped by default
    q = _unit([[0.0, 0.0], [5.0, 5.0]])
    m = _unit([[1.0, 0.0], [0.0, np.sqrt(1.2)], [5.0, 5.1]])
    assert match_descriptors(q, m).tolist() == [[1, 2]]
    assert match_descriptors(q, m, ratio=0.99).tolist() == [[0, 0], [1, 2]]
    # not mutual: both queries' nearest is map row 0, whose nearest is query 0
    q2 = _unit([[0.0, 0.0], [0.5, 0.0]])
    m2 = _unit([[0.1, 0.0], [9.0, 9.0]])
    assert match_descriptors(q2, m2, ratio=1.0).tolist() == [[0, 0]]
    assert match_descriptors(q2, m2, ratio=1.0, mutual=False).tolist() == [[0, 0], [1, 0]]
    assert match_descriptors(q2, m2).tolist() == [[0, 0]]  # query 1 passes the ratio test, not the mutual one
    # the ratio test still applies where the mutual test passes
    assert match_descriptors(_unit([[0.0, 0.0]]), _unit([[1.0, 0.0], [0.0, 1.05]])).tolist() == []


def test_ratio_one_switches_the_ratio_test_off_and_two_map_rows_are_tested():
    tie = _unit([[1.0, 0.0], [1.0, 0.0]])  # two equal map rows: best and second tie
    assert match_descriptors(_unit([[1.0, 0.0]]), tie, ratio=1.0, mutual=False).tolist() == [[0, 0]]
    assert match_descriptors(_unit([[1.0, 0.0]]), tie, ratio=0.8, mutual=False).tolist() == []
    # one map row: nothing to compare with, the match stands
    assert match_descriptors(_unit([[1.0, 0.0]]), _unit([[1.0, 0.1]])).tolist() == [[0, 0]]
    # each query row is compared with its own second nearest, not the matrix's: query 0's best
    # (0.5) is far below its own second (about 100) but not below query 1's second (0.1)
    q = _unit([[0.0, 0.0], [10.0, 0.0]])
    m = _unit([[np.sqrt(0.5), 0.0], [10.0, np.sqrt(0.05)], [10.0, np.sqrt(0.1)]])
    assert match_descriptors(q, m).tolist() == [[0, 0], [1, 1]]
    assert match_descriptors(_unit([[0.0]]), np.empty((0, 1), np.float32)).shape == (0, 2)


def test_binary_descriptors_compare_distances_not_squares_with_the_ratio():
    q = np.zeros((1, 2), np.uint8)
    # Hamming 7 against 10: 0.7 < 0.8 kept (squared: 0.49 < 0.64 would keep too, but 0.7 > 0.64)
    seven_ten = np.array([[0b01111111, 0], [0xFF, 0b11000000]], np.uint8)
    assert match_descriptors(q, seven_ten, mutual=False).tolist() == [[0, 0]]
    # 8 against 10 is exactly the ratio: dropped (strictly closer is required)
    eight_ten = np.array([[0xFF, 0], [0xFF, 0b11000000]], np.uint8)
    assert match_descriptors(q, eight_ten, mutual=False).tolist() == []


def test_the_epipolar_distance_is_in_pixels_whatever_the_scale_of_f():
    """A rectified pair (pure sideways translation, K = I): epipolar lines are image rows, so a
    point 3 px off its row is 3 px from its line — with F scaled by 0.5, 1 or 4."""
    F = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    pts0 = np.array([[10.0, 20.0], [-4.0, 7.0]])
    pts1 = np.array([[30.0, 23.0], [8.0, 7.0]])
    for scale in (0.5, 1.0, 4.0):
        assert np.allclose(epipolar_errors(scale * F, pts0, pts1), [3.0, 0.0], atol=1e-12)
    # image 0 at twice the scale of image 1 (G = F diag(1/2, 1/2, 1)), F halved once more:
    # x0 = (4, 2) -> l1 = (0, -1, 1) up to scale, the row y = 1, 3 px from x1 = (7, 4);
    # x1 -> l0 = (0, 1/2, -4), the row y = 8, 6 px from x0: the larger, 6, is reported
    half = np.diag([0.5, 0.5, 1.0])
    assert epipolar_errors(0.5 * F @ half, np.array([[4.0, 2.0]]), np.array([[7.0, 4.0]])).tolist() == [6.0]
    # and the other way round (image 1 at twice the scale): x0 = (2, 1) -> the row y = 2, 6 px from
    # x1 = (14, 8); x1 -> the row y = 4, 3 px from x0: 6 again, now from image 1's line
    assert epipolar_errors(0.5 * half @ F, np.array([[2.0, 1.0]]), np.array([[14.0, 8.0]])).tolist() == [6.0]


def test_the_fundamental_matrix_is_the_cross_product_form_of_the_relative_pose():
    K0 = np.array([[400.0, 0.0, 160.0], [0.0, 380.0, 120.0], [0.0, 0.0, 1.0]])
    K1 = np.array([[300.0, 0.0, 150.0], [0.0, 310.0, 110.0], [0.0, 0.0, 1.0]])
    R0, R1 = camera_rotation(0.3, pitch_rad=0.1), camera_rotation(-0.2, pitch_rad=-0.05)
    c0, c1 = np.array([0.5, -1.0, 1.5]), np.array([1.7, 0.4, 1.1])
    P0, P1 = np.c_[R0.T, -R0.T @ c0], np.c_[R1.T, -R1.T @ c1]
    F = fundamental_from_poses(K0, K1, P0, P1)
    R = R1.T @ R0
    t = P1[:, 3] - R @ P0[:, 3]
    tx = np.stack([np.cross(t, e) for e in np.eye(3)], axis=1)  # [t]x v = t x v, column by column
    expected = np.linalg.inv(K1).T @ tx @ R @ np.linalg.inv(K0)
    assert np.allclose(F, expected, atol=1e-12)
    # and a world point seen by both lies on its lines
    X = np.array([3.0, 9.0, 2.0])
    x0, x1 = K0 @ (P0 @ np.r_[X, 1.0]), K1 @ (P1 @ np.r_[X, 1.0])
    assert epipolar_errors(F, (x0[:2] / x0[2])[None], (x1[:2] / x1[2])[None])[0] < 1e-9


def _poses(n: int) -> np.ndarray:
    return np.stack([np.eye(3)] * n)


def test_pairs_keep_their_thresholds_inclusive():
    centres = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    # 1 m apart exactly at min_distance_m 1: kept; 2 m apart at max 2: kept (the tree's ball is closed)
    assert pairs_from_poses(centres, _poses(3), max_distance_m=2.0, min_distance_m=1.0) == [(0, 1), (1, 2)]
    # a quarter turn at max_angle_deg 90: kept (arccos(0) is 90 exactly)
    turned = np.stack([np.eye(3), camera_rotation(np.pi / 2), np.eye(3)])
    assert np.degrees(np.arccos(turned[0][:, 2] @ turned[1][:, 2])) == 90.0
    assert pairs_from_poses(centres, turned, max_distance_m=2.0, max_angle_deg=90.0) == [(0, 1), (1, 2)]
    assert pairs_from_poses(centres, turned, max_distance_m=2.0, max_angle_deg=89.0) == []
    # sub-metre and sub-degree thresholds are settings like any other
    assert pairs_from_poses(centres, _poses(3), max_distance_m=0.5, max_angle_deg=0.5) == []


def test_a_frame_without_neighbours_stops_nothing():
    centres = np.array([[-50.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    assert pairs_from_poses(centres, _poses(4), max_distance_m=1.5) == [(1, 2), (2, 3)]


def test_the_nearest_partners_are_chosen_by_distance_then_by_index():
    """Frame 0 at the origin, 24 frames exactly 5 m from it (integer triples (3, 4, 0) and their
    permutations and signs) and frames farther out: it keeps the 3 nearest, ties in index order."""
    triples = [(s0 * a, s1 * b, 0.0) for a, b in ((3.0, 4.0), (4.0, 3.0)) for s0 in (1, -1) for s1 in (1, -1)]
    ring = sorted({t[k:] + t[:k] for t in triples for k in range(3)})
    far = [(6.0, 0.0, 0.0), (0.0, -6.0, 0.0), (0.0, 0.0, 6.5)]
    centres = np.array(
        [(0.0, 0.0, 0.0), *[p for pair in zip(far, ring[:3], strict=True) for p in pair], *ring[3:]]
    )
    assert len(centres) == 1 + 3 + 24 and sorted(np.linalg.norm(centres, axis=1))[1:25] == [5.0] * 24
    pairs = pairs_from_poses(centres, _poses(len(centres)), max_distance_m=7.0, max_pairs_per_frame=3)
    assert [p for p in pairs if p[0] == 0] == [(0, 2), (0, 4), (0, 6)]


def test_viewing_angles_survive_rounding_past_one():
    """A unit optical axis whose dot product with itself rounds to 1 + 2e-16: 0° (not NaN) to its
    own direction, 180° to the opposite one."""
    R = camera_rotation(0.15212593485435555, pitch_rad=-0.18975812444104434)
    assert R[:, 2] @ R[:, 2] > 1.0
    opposite = R @ np.diag([-1.0, 1.0, -1.0])
    angles = viewing_angles_deg(np.stack([R, R, opposite]), 0, np.array([1, 2]))
    assert angles.tolist() == [0.0, 180.0]


def test_bad_pair_settings_are_named():
    with pytest.raises(
        ValueError, match=r"max_distance_m \(0.0\) and max_angle_deg \(30.0\) must be positive"
    ):
        pairs_from_poses(np.zeros((2, 3)), _poses(2), max_distance_m=0.0)
    with pytest.raises(ValueError, match=r"max_angle_deg \(0.0\) must be positive"):
        pairs_from_poses(np.zeros((2, 3)), _poses(2), max_angle_deg=0.0)
    with pytest.raises(Exception, match=r"\bmapping\.build\.pairs\b"):
        pairs_from_poses(np.zeros((2, 3)), _poses(2), max_pairs=3)
