"""Known answers for cameras with non-square pixels (fx != fy) and for compass headings on the
boundary (exactly 0 and 360) in the metadata.

Every test camera elsewhere has fx = fy, so an fx/fy swap anywhere intrinsics travel (the pinhole
projection, the calibration matrix, COLMAP's camera, the map's cameras.json and map.json, the
fundamental matrix, PnP) passes them all; here each of those places is checked with fx = 400,
fy = 250. Headings: 360 is north as 0 is, so it is wrapped to 0 at ingestion (and named in the
report), and two frames facing 0 and 360 agree for pairing's heading filter.
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from tests.support import ingest, ingestion_params, raw_layout

from night_pipeline.geometry import Intrinsics, Pose, camera_rotation, project, rotation_angle_deg
from night_pipeline.mapping.localize import estimate_pose
from night_pipeline.mapping.matching import epipolar_errors, fundamental_from_poses
from night_pipeline.mapping.sfm_map import SfMMap, map_cameras
from night_pipeline.mapping.triangulation import cam_from_world, colmap_camera
from night_pipeline.pairing.candidates import GpsIndex, heading_difference_deg

K = Intrinsics(width=320, height=240, fx=400.0, fy=250.0, cx=161.5, cy=118.25)


def _points(n=60, seed=0) -> np.ndarray:
    """World points 4-9 m in front of a camera at the origin looking along +x (east)."""
    rng = np.random.default_rng(seed)
    return np.c_[rng.uniform(4, 9, n), rng.uniform(-2, 2, n), rng.uniform(-1.5, 1.5, n)]


def test_the_pinhole_projection_scales_x_by_fx_and_y_by_fy():
    pose = Pose(np.zeros(3), np.eye(3))  # camera axes = world axes: x right, y down, z forward
    uv, z = project(np.array([[1.0, 1.0, 2.0], [0.0, 0.0, 5.0]]), pose, K)
    assert uv.tolist() == [[161.5 + 400.0 * 0.5, 118.25 + 250.0 * 0.5], [161.5, 118.25]]
    assert z.tolist() == [2.0, 5.0]
    assert K.matrix.tolist() == [[400.0, 0.0, 161.5], [0.0, 250.0, 118.25], [0.0, 0.0, 1.0]]
    assert K.to_dict() == {"model": "PINHOLE", "width": 320, "height": 240, "fx": 400.0, "fy": 250.0,
                           "cx": 161.5, "cy": 118.25}  # fmt: skip


def test_colmaps_camera_projects_as_the_project_does():
    camera = colmap_camera(K)
    assert camera.params.tolist() == [400.0, 250.0, 161.5, 118.25]  # PINHOLE: fx, fy, cx, cy
    rotation = camera_rotation(np.radians(20.0), pitch_rad=np.radians(3.0))
    centre = np.array([-1.0, 0.5, 0.2])
    points = _points()
    expected, depth = project(points, Pose(centre, rotation), K)
    assert (depth > 0).all()
    in_camera = (points - centre) @ rotation  # = cam_from_world applied to the points
    rigid = cam_from_world(centre, rotation)
    assert np.allclose([rigid * p for p in points], in_camera)
    got = np.array([camera.img_from_cam(p) for p in in_camera])
    assert np.allclose(got, expected, atol=1e-9)


def test_the_map_reads_fx_and_fy_from_cameras_json_and_map_json(tmp_path):
    frames = pd.DataFrame({"frame_id": ["a", "b"], "camera": "cam0"})
    cameras = {"cam0": {"model": "PINHOLE", **{k: v for k, v in K.to_dict().items() if k != "model"}}}
    assert map_cameras(frames, cameras, "day_1") == {"cam0": K.to_dict()}
    (tmp_path / "map.json").write_text(json.dumps({"camera": K.to_dict()}))
    assert SfMMap(tmp_path).intrinsics == K


def test_the_fundamental_matrix_of_a_non_square_camera_puts_true_matches_on_their_lines():
    points = _points()
    poses = [Pose(np.zeros(3), camera_rotation(0.0)), Pose(np.array([0.0, -0.8, 0.1]), camera_rotation(0.1))]
    uv = [project(points, p, K)[0] for p in poses]
    extr = [np.c_[p.rotation.T, -p.rotation.T @ p.centre] for p in poses]
    F = fundamental_from_poses(K.matrix, K.matrix, extr[0], extr[1])
    assert epipolar_errors(F, uv[0], uv[1]).max() < 1e-6
    # the same matrix built with fx and fy swapped misplaces the lines by pixels
    swapped = Intrinsics(K.width, K.height, K.fy, K.fx, K.cx, K.cy).matrix
    assert (
        epipolar_errors(fundamental_from_poses(swapped, swapped, extr[0], extr[1]), uv[0], uv[1]).max() > 1.0
    )


def test_pnp_recovers_the_pose_of_a_non_square_camera():
    centre, rotation = (
        np.array([0.3, -0.4, 0.1]),
        camera_rotation(np.radians(-12.0), pitch_rad=np.radians(2.0)),
    )
    points = _points(80, seed=3)
    uv, _ = project(points, Pose(centre, rotation), K)
    res = estimate_pose(uv, points, SimpleNamespace(intrinsics=K))
    assert res.status == "localized" and res.inliers == 80
    assert np.linalg.norm(np.array(res.pose[:3]) - centre) < 1e-6
    from night_pipeline.geometry import quaternion_to_rotation

    assert rotation_angle_deg(quaternion_to_rotation(np.array(res.pose[3:])), rotation) < 1e-5
    swapped = Intrinsics(K.width, K.height, K.fy, K.fx, K.cx, K.cy)
    wrong = estimate_pose(uv, points, SimpleNamespace(intrinsics=swapped))
    assert wrong.status != "localized" or np.linalg.norm(np.array(wrong.pose[:3]) - centre) > 0.05


HEADINGS = [0.0, 360.0, -90.0, 359.5, 720.0, 180.0, np.nan, 0.25]


def test_headings_of_exactly_0_and_360_are_both_north_after_ingestion(tmp_path):
    traversals, tables = raw_layout(tmp_path, n=len(HEADINGS), conditions=("day",))
    tables["t0"]["heading_deg"] = HEADINGS
    index, report = ingest(traversals, tables, ingestion_params(tmp_path))
    got = index.sort_values("frame_id")["heading_deg"].to_numpy(float)
    np.testing.assert_array_equal(got, [0.0, 0.0, 270.0, 359.5, 0.0, 180.0, np.nan, 0.25])
    named = {(c["row"], c["value"], c["action"]) for c in report["coercions"] if c["column"] == "heading_deg"}
    # rows count from 2 (the CSV's header is row 1): 360, -90 and 720 are named, 0 and 359.5 are not
    assert named == {
        (3, "360.0", "wrapped to 0"),
        (4, "-90.0", "wrapped to 270"),
        (6, "720.0", "wrapped to 0"),
    }


def test_headings_of_0_and_360_agree_for_pairings_heading_filter():
    assert heading_difference_deg(
        [0.0, 360.0, 0.0, 359.0, 180.0], [360.0, 0.0, 359.0, 1.0, 0.0]
    ).tolist() == [
        0.0,
        0.0,
        1.0,
        2.0,
        180.0,
    ]
    assert np.isnan(heading_difference_deg(np.nan, 0.0))
    # day frames 1 m apart facing 360, 0, 180 and 46 degrees: a night fix facing 0 keeps the first two
    day = GpsIndex(
        np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]), np.array([360.0, 0.0, 180.0, 46.0])
    )
    idx, dist = day.candidates(
        np.array([0.4, 0.0]), 0.0, radius_m=5.0, max_candidates=4, max_heading_diff_deg=45.0
    )
    assert idx.tolist() == [0, 1] and dist == pytest.approx([0.4, 0.6])
    idx, _ = day.candidates(
        np.array([0.4, 0.0]), 360.0, radius_m=5.0, max_candidates=4, max_heading_diff_deg=45.0
    )
    assert idx.tolist() == [0, 1]
