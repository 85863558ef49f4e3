"""Per-query intrinsics in PnP (issue 33): a query is localized in its own camera — cameras.json's
camera of its frame or the query list's intrinsics, any COLMAP model, pycolmap applying the
distortion — instead of the map's; an image whose size is not its camera's is refused."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from night_pipeline.formats.colmap_model import colmap_camera
from night_pipeline.geometry import Intrinsics, quaternion_to_rotation, rotation_angle_deg
from night_pipeline.mapping.localize import Query, check_query_size, estimate_pose, localize_query
from night_pipeline.mapping.queries import QuerySources, build_queries

SIMPLE_RADIAL = {"model": "SIMPLE_RADIAL", "width": 640, "height": 480, "f": 500.0, "cx": 318.0, "cy": 242.0,
                 "k": -0.12}  # fmt: skip
OPENCV = {"model": "OPENCV", "width": 640, "height": 480, "fx": 520.0, "fy": 470.0, "cx": 322.0, "cy": 236.0,
          "k1": -0.2, "k2": 0.05, "p1": 0.002, "p2": -0.001}  # fmt: skip
NON_SQUARE = {
    "model": "PINHOLE",
    "width": 640,
    "height": 480,
    "fx": 400.0,
    "fy": 250.0,
    "cx": 320.0,
    "cy": 240.0,
}
# the map's camera: a square pinhole of the same size, no distortion
MAP = SimpleNamespace(intrinsics=Intrinsics(640, 480, 500.0, 500.0, 320.0, 240.0))


def _rotation(yaw: float, pitch: float) -> np.ndarray:
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    return np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]]) @ np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])


def _scene(entry: dict, n: int = 120, seed: int = 0):
    """World points seen by a camera of known pose, projected through ``entry`` (its distortion
    included): (pixels in COLMAP's convention, points, true centre, true R_wc)."""
    rng = np.random.default_rng(seed)
    camera = colmap_camera(entry)
    # points spread over the whole image (the distortion is largest at its edges)
    pixels = rng.uniform([5, 5], [entry["width"] - 5, entry["height"] - 5], (n, 2))
    rays = np.c_[camera.cam_from_img(pixels), np.ones(n)]
    cam_points = rays * rng.uniform(4.0, 12.0, (n, 1))
    R_wc, centre = _rotation(0.4, -0.1), np.array([2.0, -1.0, 1.5])
    world = cam_points @ R_wc.T + centre
    uv = camera.img_from_cam(cam_points)
    return uv, world, centre, R_wc


def _error(result, centre, R_wc) -> tuple[float, float]:
    return (
        float(np.linalg.norm(np.array(result.pose[:3]) - centre)),
        rotation_angle_deg(quaternion_to_rotation(np.array(result.pose[3:])), R_wc),
    )


@pytest.mark.parametrize(
    "entry", [SIMPLE_RADIAL, OPENCV, NON_SQUARE], ids=lambda e: e["model"] + str(e.get("fy"))
)
def test_a_query_is_localized_in_its_own_camera(entry):
    uv, world, centre, R_wc = _scene(entry)
    own = estimate_pose(uv, world, MAP, entry)
    assert own.status == "localized" and own.inliers == len(uv)
    metres, degrees = _error(own, centre, R_wc)
    assert metres < 1e-6 and degrees < 1e-5
    # the map's camera instead (no distortion, one focal length): the pose misses or fails
    mapped = estimate_pose(uv, world, MAP)
    assert mapped.status != "localized" or _error(mapped, centre, R_wc)[0] > 0.05


def test_a_map_from_photos_with_a_distorted_camera_localizes_in_it():
    """A map from photos alone keeps COLMAP's refined SIMPLE_RADIAL camera in map.json: a query
    without a camera of its own is localized in it."""
    uv, world, centre, R_wc = _scene(SIMPLE_RADIAL, seed=1)
    sfm = SimpleNamespace(info={"camera": SIMPLE_RADIAL})
    res = estimate_pose(uv, world, sfm)
    assert res.status == "localized" and _error(res, centre, R_wc)[0] < 1e-6
    check_query_size(np.zeros((480, 640)), None, sfm, "query q")
    with pytest.raises(ValueError, match=r"its camera \(SIMPLE_RADIAL\) is 640x480 px"):
        check_query_size(np.zeros((240, 320)), None, sfm, "query q")


def test_fx_and_fy_are_not_swapped():
    uv, world, centre, _ = _scene(NON_SQUARE, seed=2)
    swapped = {**NON_SQUARE, "fx": NON_SQUARE["fy"], "fy": NON_SQUARE["fx"]}
    wrong = estimate_pose(uv, world, MAP, swapped)
    assert wrong.status != "localized" or _error(wrong, centre, np.eye(3))[0] > 0.05


def test_an_image_of_another_size_than_its_camera_is_refused():
    image = np.zeros((480, 640, 3), np.uint8)
    check_query_size(image, SIMPLE_RADIAL, MAP, "query q")  # its size: fine
    with pytest.raises(ValueError, match=r"query q is 320x240 px, its camera \(OPENCV\) is 640x480 px"):
        check_query_size(image[:240, :320], OPENCV, MAP, "query q")
    with pytest.raises(ValueError, match=r"the map's camera is 640x480 px"):  # no camera: the map's
        check_query_size(image[:240, :320], None, MAP, "query q")


def test_localize_query_uses_the_query_camera_and_refuses_a_wrong_one(wall_map, wall_scene):
    sfm, _ = wall_map
    frame = wall_scene["frames"].iloc[4]
    path = str(wall_scene["root"] / frame["path"])
    own = {"model": "PINHOLE", **{k: v for k, v in sfm.intrinsics.to_dict().items() if k != "model"}}
    as_map = localize_query(Query(frame["frame_id"], "night_input", None, (0.0, 0.0, 0.0), path=path), sfm,
                            retrievals=["global"], k=3)  # fmt: skip
    in_own = localize_query(
        Query(frame["frame_id"], "night_input", None, (0.0, 0.0, 0.0), path=path, camera=own),
        sfm,
        retrievals=["global"],
        k=3,
    )
    assert in_own[0]["status"] == "localized"
    assert [in_own[0][c] for c in "xyz"] == pytest.approx([as_map[0][c] for c in "xyz"], abs=1e-9)
    # a camera of the same size but another focal length: PnP runs in it (another pose, or none)
    longer = {**own, "fx": own["fx"] * 1.3, "fy": own["fy"] * 1.3}
    in_longer = localize_query(
        Query(frame["frame_id"], "night_input", None, (0.0, 0.0, 0.0), path=path, camera=longer),
        sfm,
        retrievals=["global"],
        k=3,
    )[0]
    moved = np.linalg.norm(np.array([in_longer[c] - as_map[0][c] for c in "xyz"], float))
    assert in_longer["status"] != "localized" or moved > 0.05
    wrong = {**own, "width": own["width"] * 2, "height": own["height"] * 2}
    with pytest.raises(ValueError, match="the wrong camera for this image"):
        localize_query(
            Query(frame["frame_id"], "night_input", None, (0.0, 0.0, 0.0), path=path, camera=wrong),
            sfm,
            retrievals=["global"],
            k=3,
        )


def test_build_queries_gives_each_query_its_frame_camera(tmp_path):
    frames = pd.DataFrame(
        {"frame_id": ["n1", "n2"], "camera": ["night_0", "night_1"], "path": ["a.png", "b.png"],
         "x": 0.0, "y": 0.0, "z": 0.0}
    )  # fmt: skip
    cameras = {"night_0": SIMPLE_RADIAL, "night_1": OPENCV}
    inputs = [("n1", "night_input", "raw", None), ("n2", "night_input", "raw", None)]
    got = list(build_queries(frames, inputs, QuerySources(tmp_path, {}, cameras=cameras)))
    assert [q.camera for q in got] == [SIMPLE_RADIAL, OPENCV]
    assert all(q.camera is None for q in build_queries(frames, inputs, QuerySources(tmp_path, {})))
    with pytest.raises(ValueError, match=r"camera 'night_1' of query n2 is missing from cameras.json"):
        list(build_queries(frames, inputs, QuerySources(tmp_path, {}, cameras={"night_0": SIMPLE_RADIAL})))
