"""A known-pose map of several cameras with distortion (issue 33): Aachen's reference model has a
SIMPLE_RADIAL camera per database image, RobotCar's three rig cameras. The wall scene is rendered
through each camera's own model (pycolmap's ``cam_from_img``), so the true answer is known: the
facade's points at their depth, and queries in their own cameras at their true poses."""

from __future__ import annotations

import copy

import cv2
import numpy as np
import pandas as pd
import pytest
from tests.conftest import FAST_SIFT, TEXEL_M, WALL_ORIGIN, WALL_Y, pose_at, wall_texture

from night_pipeline.formats.colmap_model import colmap_camera
from night_pipeline.geometry import rotation_to_quaternion
from night_pipeline.ingestion.config import check_cameras
from night_pipeline.mapping.features import LocalFeatures, save_features
from night_pipeline.mapping.matching import fundamental_from_poses
from night_pipeline.mapping.sfm_map import SfMMap, _match_map_pair, build_map, map_cameras, undistorted_pixels
from night_pipeline.pipelines.map_localization.nodes import localize_on_map

# two database cameras of different sizes, barrel and pincushion distortion, and a query camera
CAMERAS = {
    "db_1": {"model": "SIMPLE_RADIAL", "width": 320, "height": 240, "f": 277.0, "cx": 161.0, "cy": 119.0,
             "k": -0.2},
    "db_2": {"model": "SIMPLE_RADIAL", "width": 400, "height": 300, "f": 330.0, "cx": 198.0, "cy": 152.0,
             "k": 0.15},
    "night_1": {"model": "OPENCV", "width": 360, "height": 270, "fx": 300.0, "fy": 296.0, "cx": 181.0,
                "cy": 134.0, "k1": -0.15, "k2": 0.02, "p1": 0.001, "p2": -0.001},
}  # fmt: skip


def render_in(texture: np.ndarray, centre: np.ndarray, rotation_wc: np.ndarray, entry: dict) -> np.ndarray:
    """The facade seen through ``entry``'s camera, its distortion included: each pixel's ray
    (pycolmap's ``cam_from_img`` at the pixel's centre, COLMAP's convention) meets the wall."""
    camera = colmap_camera(entry)
    w, h = entry["width"], entry["height"]
    u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    rays = np.c_[camera.cam_from_img(np.c_[u.ravel(), v.ravel()]), np.ones(w * h)]
    R_cw = rotation_wc.T
    origin = np.array([WALL_ORIGIN[0], WALL_Y, WALL_ORIGIN[1]])
    # texel (i, j, 1) -> camera ray; its inverse takes each pixel's ray to its texel
    M = np.stack([R_cw @ [TEXEL_M, 0, 0], R_cw @ [0, 0, -TEXEL_M], R_cw @ (origin - centre)], axis=1)
    texel = rays @ np.linalg.inv(M).T
    mx, my = (np.float32(texel[:, i] / texel[:, 2]).reshape(h, w) for i in (0, 1))
    return cv2.remap(texture, mx, my, cv2.INTER_LINEAR, borderValue=0)


def _frames(
    root, texture, shots: list[tuple[float, str]], traversal: str, condition: str = "day"
) -> pd.DataFrame:
    """Frames of ``traversal`` at ``shots`` (x along the facade, camera name), rendered through
    their cameras."""
    rows = []
    for i, (x, cam) in enumerate(shots):
        c, r = pose_at(float(x))
        fid, entry = f"{traversal}_{i:05d}", CAMERAS[cam]
        rel = f"{traversal}/{fid}.png"
        (root / traversal).mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(root / rel), render_in(texture, c, r, entry))
        q = rotation_to_quaternion(r)
        rows.append({"frame_id": fid, "traversal": traversal, "condition": condition, "camera": cam,
                     "path": rel, "width": entry["width"], "height": entry["height"],
                     "x": c[0], "y": c[1], "z": c[2], "qw": q[0], "qx": q[1], "qy": q[2],
                     "qz": q[3]})  # fmt: skip
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    root = tmp_path_factory.mktemp("distorted_wall")
    texture = wall_texture(0)
    # every other frame in the other camera
    shots = [(x, "db_1" if i % 2 == 0 else "db_2") for i, x in enumerate(np.arange(0.0, 8.5, 1.0))]
    frames = _frames(root, texture, shots, "day_1")
    out = root / "map"
    stats = build_map(frames, root, map_cameras(frames, CAMERAS, "day_1"), out, features=FAST_SIFT,
                      min_points=100, progress=False, name="day_1")  # fmt: skip
    return {"root": root, "texture": texture, "frames": frames, "sfm": SfMMap(out), "stats": stats}


def _depth_errors(sfm: SfMMap) -> np.ndarray:
    xyz = np.array([p.xyz for p in sfm.reconstruction.points3D.values()])
    return np.abs(xyz[:, 1] - WALL_Y) / WALL_Y


def test_undistorted_pixels_are_the_distortion_free_pinholes_projections():
    entry = CAMERAS["db_1"]
    camera = colmap_camera(entry)
    rays = np.array([[0.0, 0.0, 1.0], [0.4, -0.3, 1.0], [-0.5, 0.35, 2.0]])
    distorted = np.array([camera.img_from_cam(r) for r in rays])
    ideal = rays[:, :2] / rays[:, 2:] * entry["f"] + [entry["cx"], entry["cy"]]
    assert np.allclose(undistorted_pixels(entry, distorted), ideal, atol=1e-9)
    # (0.4, -0.3) lies 0.5 from the centre: SIMPLE_RADIAL's k = -0.2 pulls it in by 5 %
    assert np.allclose(distorted[1], [161.0 + 277.0 * 0.4 * 0.95, 119.0 - 277.0 * 0.3 * 0.95])
    pinhole = {
        "model": "PINHOLE",
        "width": 320,
        "height": 240,
        "fx": 277.0,
        "fy": 277.0,
        "cx": 161.0,
        "cy": 119.0,
    }
    assert undistorted_pixels(pinhole, distorted) is distorted
    assert undistorted_pixels(None, distorted) is distorted


def test_the_epipolar_check_undistorts_each_cameras_keypoints(tmp_path):
    """True matches between a barrel-distorted and a pincushion-distorted view lie on their lines
    once undistorted; taken as they are, many lie pixels off and are dropped."""
    rng = np.random.default_rng(3)
    X = np.c_[rng.uniform(-3, 3, 40), np.full(40, WALL_Y), rng.uniform(0, 3, 40)]
    entries = [CAMERAS["db_1"], CAMERAS["db_2"]]
    extr, pix = [], []
    for (c, r), entry in zip((pose_at(0.0), pose_at(1.0)), entries, strict=True):
        P = np.c_[r.T, -r.T @ c]
        camera = colmap_camera(entry)
        in_cam = (P @ np.c_[X, np.ones(40)].T).T
        extr.append(P)
        pix.append((np.array([camera.img_from_cam(p) for p in in_cam]) - 0.5).astype(np.float32))  # OpenCV's
    pix[1][:5, 1] += 12.0  # five matches moved 12 px off their epipolar lines
    desc = rng.random((40, 128)).astype(np.float32)
    (tmp_path / "features").mkdir()
    save_features(tmp_path / "features" / "a.npz", LocalFeatures(pix[0], desc))
    save_features(tmp_path / "features" / "b.npz", LocalFeatures(pix[1], desc))
    K = [np.asarray(colmap_camera(e).calibration_matrix()) for e in entries]
    F = fundamental_from_poses(K[0], K[1], extr[0], extr[1])
    options = {"out": tmp_path, "conf": "sift", "matcher": {"ratio": 0.8}, "max_epipolar_px": 1.0}
    kept = _match_map_pair(("a.npz", "b.npz", F, *entries), **options)
    assert sorted(kept[:, 0].tolist()) == list(range(5, 40))
    as_they_are = _match_map_pair(("a.npz", "b.npz", F, None, None), **options)
    assert len(as_they_are) < 35, "without undistortion, true matches off their lines are lost"


def test_a_map_of_two_distorted_cameras_keeps_each_and_puts_its_points_on_the_facade(scene, tmp_path):
    sfm, stats = scene["sfm"], scene["stats"]
    assert stats["registered_frames"] == 9 and stats["points3D"] > 500
    depth_error = _depth_errors(sfm)
    assert np.mean(depth_error <= 0.01) >= 0.98 and np.median(depth_error) < 0.002
    assert stats["mean_reprojection_error_px"] < 0.3
    cameras = {c.camera_id: c for c in sfm.reconstruction.cameras.values()}
    assert [(c.model.name, c.width, c.height) for _, c in sorted(cameras.items())] == [
        ("SIMPLE_RADIAL", 320, 240),
        ("SIMPLE_RADIAL", 400, 300),
    ]
    assert cameras[2].params.tolist() == [330.0, 198.0, 152.0, 0.15]
    for image in sfm.reconstruction.images.values():
        row = sfm.frames[sfm.frames["frame_id"] == image.name].iloc[0]
        assert image.camera_id == {"db_1": 1, "db_2": 2}[row["camera"]]
    assert sfm.camera is None and sfm.cameras == {k: CAMERAS[k] for k in ("db_1", "db_2")}
    assert sfm.frames["camera"].tolist() == scene["frames"]["camera"].tolist()
    with pytest.raises(ValueError, match=r"has 2 cameras; a query needs a camera of its own"):
        _ = sfm.intrinsics
    # the same images taken as distortion-free: the points leave the facade
    pinholes = {k: {**CAMERAS[k], "k": 0.0} for k in ("db_1", "db_2")}
    build_map(scene["frames"], scene["root"], pinholes, tmp_path / "m", features=FAST_SIFT, min_points=10,
              progress=False, name="day_1")  # fmt: skip
    assert np.mean(_depth_errors(SfMMap(tmp_path / "m")) <= 0.01) < 0.5


def test_queries_are_localized_in_their_own_distorted_cameras(scene, test_parameters):
    """localize_on_map on the two-camera map: night frames of a third (OPENCV) camera, converted
    to their true bright views, localize at their true poses in their own camera; without their
    cameras the node stops, naming the query, since the map has no one camera to assume."""
    root, texture = scene["root"], scene["texture"]
    dark = (texture * 0.02).astype(np.uint8)
    night = _frames(root, dark, [(x, "night_1") for x in (1.5, 3.5, 5.5)], "night_1", "night")
    converted = {}
    for r in night.itertuples(index=False):
        centre, rotation = pose_at(r.x)
        converted[f"clahe/{r.frame_id}"] = render_in(texture, centre, rotation, CAMERAS["night_1"])
    frame_index = pd.concat([scene["frames"], night], ignore_index=True)
    split = frame_index[["frame_id"]].assign(
        split="test", place_id=[f"P{int(x // 2)}" for x in frame_index["x"]]
    )
    params = copy.deepcopy(test_parameters["map_localization"]["run"])
    params["raw_root"] = str(root)
    params["queries"] = {
        "day_traversals": [],
        "stride": 1,
        "split": "test",
        "baselines": {},
        "composites": {},
    }
    params["localize"].update({"k": 3, "retrievals": ["global", "oracle"]})
    args = ({"sift": scene["sfm"]}, frame_index, split, converted, None, None, params)
    rows = localize_on_map(*args, raw_cameras=CAMERAS)
    clahe = rows[rows["input"] == "night → clahe"]
    assert len(clahe) == 3 * 2 and (clahe["status"] == "localized").all()
    assert (clahe["translation_error_m"] < 0.05).all() and (clahe["rotation_error_deg"] < 0.5).all()
    with pytest.raises(
        ValueError, match=r"query night_1_00000 has no camera of its own .* the maps have 2 cameras"
    ):
        localize_on_map(*args)
    wrong = {**CAMERAS, "night_1": {**CAMERAS["night_1"], "width": 320, "height": 240}}
    with pytest.raises(ValueError, match=r"night_1_00000 is 360x270 px, its camera 'night_1' 320x240 px"):
        localize_on_map(*args, raw_cameras=wrong)


def test_map_cameras_takes_every_camera_and_names_what_is_wrong():
    frames = pd.DataFrame({"frame_id": ["a", "b", "c"], "camera": ["db_2", "db_1", "db_2"]})
    assert map_cameras(frames, CAMERAS, "day_1") == {k: CAMERAS[k] for k in ("db_1", "db_2")}
    with pytest.raises(ValueError, match=r"camera 'db_2' of day_1 is missing from cameras.json \(1 of its 2"):
        map_cameras(frames, {"db_1": CAMERAS["db_1"]}, "day_1")
    no_k = {k: v for k, v in CAMERAS["db_1"].items() if k != "k"}
    with pytest.raises(
        ValueError, match=r"camera 'db_1' in cameras.json: a SIMPLE_RADIAL camera needs \['k'\]"
    ):
        map_cameras(frames, {**CAMERAS, "db_1": no_k}, "day_1")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"k": float("nan")}, r"camera 'db_1' k must be a finite number, got nan"),
        ({"f": 0.0}, r"camera 'db_1' f must be a positive number, got 0.0"),
        ({"cx": -3.0}, r"camera 'db_1' cx must be a positive number, got -3.0"),
        ({"model": "FISHEYE_OF_MY_OWN"}, r"camera 'db_1': unknown COLMAP camera model 'FISHEYE_OF_MY_OWN'"),
    ],
)
def test_cameras_json_takes_colmaps_models_and_names_a_bad_parameter(change, message):
    frames = pd.DataFrame({"camera": ["db_1", "db_2"], "path": ["a.png", "b.png"], "width": [320, 400],
                           "height": [240, 300]})  # fmt: skip
    check_cameras(CAMERAS, frames, "cameras.json")  # SIMPLE_RADIAL with a negative k: fine
    with pytest.raises(ValueError, match=message):
        check_cameras({**CAMERAS, "db_1": {**CAMERAS["db_1"], **change}}, frames, "cameras.json")
