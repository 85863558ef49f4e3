"""Known answers for the 2-D–3-D matching a query's PnP rests on, and for oracle retrieval's
order (issue 34: mapping/localize.py's mutation survivors): a constructed map whose frames'
descriptors and 3-D points are chosen, so every match is known."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from night_pipeline.geometry import Intrinsics
from night_pipeline.mapping import localize
from night_pipeline.mapping.features import LocalFeatures
from night_pipeline.mapping.localize import matches_2d3d, retrieve_nearest


def _map() -> SimpleNamespace:
    """Two map frames of four keypoints: frame a's keypoints 0-2 observe points 7, 8 and 9 (its
    keypoint 3 none, -1), frame b's keypoints 0 and 1 observe 8 and 11. Descriptors are one-hot,
    so the query keypoint carrying unit vector i matches the map keypoints carrying it."""
    eye = np.eye(8, dtype=np.float32)
    features = {
        "a": LocalFeatures(np.zeros((4, 2), np.float32), eye[[0, 1, 2, 3]], (64, 48)),
        "b": LocalFeatures(np.zeros((4, 2), np.float32), eye[[1, 4, 5, 6]], (64, 48)),
    }
    points3D = {"a": np.array([7, 8, 9, -1]), "b": np.array([8, 11, -1, -1])}
    xyz = {7: [0.0, 0.0, 7.0], 8: [0.0, 0.0, 8.0], 9: [0.0, 0.0, 9.0], 11: [0.0, 0.0, 11.0]}
    return SimpleNamespace(
        info={"features": "sift"},
        features=lambda fid: features[fid],
        points3D_of=lambda fid: points3D[fid],
        xyz=lambda ids: np.array([xyz[int(i)] for i in ids], float).reshape(-1, 3),
    )


# the query's keypoints at x = 10 i, carrying unit vectors 0, 1, 3, 4, 7
QUERY = LocalFeatures(
    np.array([[10.0 * i, 5.0] for i in range(5)], np.float32),
    np.eye(8, dtype=np.float32)[[0, 1, 3, 4, 7]],
    (64, 48),
)


def test_every_query_keypoint_meets_the_3d_points_its_matches_observe():
    p2d, p3d = matches_2d3d(QUERY, _map(), ["a", "b"])
    # keypoint 0 -> a:0 -> 7; keypoint 1 -> a:1 and b:0, both point 8, counted once; keypoint 2 ->
    # a:3, which observes no point; keypoint 3 -> b:1 -> 11; keypoint 4 matches nothing
    assert p2d.tolist() == [[0.5, 5.5], [10.5, 5.5], [30.5, 5.5]]  # COLMAP's pixel convention
    assert p3d[:, 2].tolist() == [7.0, 8.0, 11.0]
    only_a = matches_2d3d(QUERY, _map(), ["a"])
    assert only_a[1][:, 2].tolist() == [7.0, 8.0]


def test_no_match_gives_empty_arrays_of_the_points_shapes():
    lonely = LocalFeatures(np.zeros((1, 2), np.float32), np.eye(8, dtype=np.float32)[[7]], (64, 48))
    p2d, p3d = matches_2d3d(lonely, _map(), ["a", "b"])
    assert p2d.shape == (0, 2) and p3d.shape == (0, 3)


def test_a_map_frame_is_matched_once_per_query_across_retrievals(monkeypatch):
    calls = []
    real = localize.match_features
    monkeypatch.setattr(localize, "match_features", lambda *a, **k: calls.append(1) or real(*a, **k))
    cache: dict = {}
    first = matches_2d3d(QUERY, _map(), ["a", "b"], cache)
    second = matches_2d3d(QUERY, _map(), ["b", "a"], cache)  # another retrieval, the same frames
    assert len(calls) == 2 and all(np.array_equal(x, y) for x, y in zip(first, second, strict=True))
    # localize hands its cache on: a second retrieval of the same frames matches nothing again
    sfm = _map()
    localize.localize(QUERY, sfm, ["a"], cache, min_matches=50)
    assert len(calls) == 2


def test_an_unknown_match_setting_is_named():
    with pytest.raises(Exception, match=r"\bmap_localization\.localize\.match\b"):
        matches_2d3d(QUERY, _map(), ["a"], ratio_test=0.7)


def test_oracle_retrieval_breaks_ties_in_the_maps_order():
    """Frames at one distance (a car standing still records many) come back in the map's order,
    however many there are (numpy's default sort is not stable beyond 16 elements)."""
    n = 40
    frames = pd.DataFrame({"frame_id": [f"f{i:02d}" for i in range(n)], "x": 1.0, "y": 2.0, "z": 0.0})
    frames.loc[[5, 30], "x"] = 1.5  # two frames half a metre off: the last two
    sfm = SimpleNamespace(frames=frames)
    got = retrieve_nearest(sfm, np.array([1, 2, 0]), n)  # an integer centre, as a user may give
    assert got == [f"f{i:02d}" for i in range(n) if i not in (5, 30)] + ["f05", "f30"]


# a pinhole map camera, and points seen by it at a known pose (the identity)
_CAMERA = SimpleNamespace(intrinsics=Intrinsics(640, 480, 500.0, 500.0, 320.0, 240.0))


def _correspondences(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    world = np.c_[rng.uniform(-2, 2, (n, 2)), rng.uniform(4, 8, n)]
    pixels = world[:, :2] / world[:, 2:] * 500.0 + [320.0, 240.0]
    return pixels, world


def test_four_correspondences_are_tried_and_three_are_too_few():
    pixels, world = _correspondences(4)
    four = localize.estimate_pose(pixels, world, _CAMERA, min_matches=0, min_inliers=4)
    assert four.status == "localized" and four.matches_2d3d == 4 and four.inliers == 4
    assert np.allclose(four.pose, [0, 0, 0, 1, 0, 0, 0], atol=1e-6)
    three = localize.estimate_pose(pixels[:3], world[:3], _CAMERA, min_matches=0, min_inliers=0)
    assert (three.status, three.reason, three.matches_2d3d) == ("failed", localize.TOO_FEW_MATCHES, 3)


def test_each_failure_keeps_its_reason_and_its_match_count(monkeypatch):
    import pycolmap

    pixels, world = _correspondences(30)
    few = localize.estimate_pose(pixels, world, _CAMERA, min_inliers=31)
    assert few.record()["status"] == "failed" and few.reason == localize.TOO_FEW_INLIERS
    assert (few.matches_2d3d, few.inliers) == (30, 30) and np.isnan(few.pose).all()
    # pycolmap finds no pose at all (it returns None): a failure with that reason
    monkeypatch.setattr(pycolmap, "estimate_and_refine_absolute_pose", lambda *a, **k: None)
    none = localize.estimate_pose(pixels, world, _CAMERA)
    assert (none.status, none.reason, none.matches_2d3d, none.inliers) == ("failed", localize.NO_POSE, 30, 0)


def test_a_bad_pose_setting_and_a_bad_query_camera_are_named():
    pixels, world = _correspondences(12)
    with pytest.raises(Exception, match=r"\bmap_localization\.localize\.pose\b"):
        localize.estimate_pose(pixels, world, _CAMERA, max_reprojection_px=4.0)
    no_k = {"model": "SIMPLE_RADIAL", "width": 640, "height": 480, "f": 500.0, "cx": 320.0, "cy": 240.0}
    with pytest.raises(ValueError, match=r"^query: a SIMPLE_RADIAL camera needs \['k'\]"):
        localize.query_camera(no_k, _CAMERA)


def test_gps_prior_retrieval_without_the_maps_fixes_fails_as_without_the_querys(wall_map, wall_scene):
    sfm, _ = wall_map
    frame = wall_scene["frames"].iloc[3]
    path = str(wall_scene["root"] / frame["path"])
    centre = (float(frame["x"]), float(frame["y"]), float(frame["z"]))
    with_fix = localize.Query(frame["frame_id"], "day as is", None, centre, path=path, gps=(3.0, 0.0))
    (record,) = localize.localize_query(with_fix, sfm, None, retrievals=["gps_prior"], k=3)
    assert (record["status"], record["reason"], record["retrieved"]) == ("failed", localize.NO_GPS_FIX, "")


def test_a_query_of_features_the_map_cannot_match_is_named(wall_map, wall_scene):
    sfm, _ = wall_map
    frame = wall_scene["frames"].iloc[3]
    query = localize.Query(frame["frame_id"], "night as is", "orb", (0.0, 0.0, 0.0),
                           path=str(wall_scene["root"] / frame["path"]))  # fmt: skip
    with pytest.raises(ValueError, match=rf"query 'night as is' of {frame['frame_id']} has orb features"):
        localize.localize_query(query, sfm, retrievals=["oracle"], k=3)
