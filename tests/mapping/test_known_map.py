"""Known answers for the map on disk and its building (issue 34: mapping/sfm_map.py's and
triangulation.py's mutation survivors): the statistics counted from the model's own tracks, the
map's hloc files holding exactly its verified matches, every ``mapping.build`` setting reaching
what it configures (and map.json), a map rebuilt in place being reopened, the cameras' names, and
each refusal naming what is wrong."""

from __future__ import annotations

import json
import logging
import os
import pickle
import shutil

import cv2
import numpy as np
import pandas as pd
import pytest

from night_pipeline.formats.hloc_h5 import read_matches, read_pairs
from night_pipeline.frames import read_frame
from night_pipeline.geometry import Intrinsics
from night_pipeline.mapping import sfm_map
from night_pipeline.mapping.pairs import pairs_from_poses
from night_pipeline.mapping.sfm_map import (
    MAPS_INDEX,
    SfMMaps,
    build_map,
    feature_confs,
    frame_cameras,
    map_cameras,
    poses_of,
)
from night_pipeline.mapping.triangulation import map_statistics
from night_pipeline.pairing.retrieval import global_descriptor


def test_map_statistics_are_the_models_own_tracks_and_errors(wall_map):
    sfm, stats = wall_map
    rec = sfm.reconstruction
    points = list(rec.points3D.values())
    observations = sum(len(p.track.elements) for p in points)
    assert observations > 2 * len(points) > 200
    expected = {
        "registered_frames": len(rec.images),
        "points3D": len(points),
        "observations": observations,
        "mean_track_length": observations / len(points),
        "mean_reprojection_error_px": float(np.mean([p.error for p in points])),
    }
    got = map_statistics(rec)
    assert got.keys() == expected.keys()
    assert got == pytest.approx(expected, rel=1e-9)
    assert {k: stats[k] for k in expected} == pytest.approx(expected, rel=1e-9)


def test_an_empty_model_has_no_track_length_and_no_reprojection_error():
    import pycolmap

    got = map_statistics(pycolmap.Reconstruction())
    assert {k: v for k, v in got.items() if k != "mean_reprojection_error_px"} == {
        "registered_frames": 0,
        "points3D": 0,
        "observations": 0,
        "mean_track_length": 0.0,
    }
    assert np.isnan(got["mean_reprojection_error_px"])  # not pycolmap's 0.0: no error was measured


def test_points3D_of_gives_each_keypoints_point_or_minus_one(wall_map):
    sfm, _ = wall_map
    fid = sfm.frames["frame_id"].iloc[2]
    ids = sfm.points3D_of(fid)
    image = next(i for i in sfm.reconstruction.images.values() if i.name == fid)
    assert ids.dtype == np.int64 and len(ids) == len(image.points2D)
    expected = [p.point3D_id if p.has_point3D() else -1 for p in image.points2D]
    assert ids.tolist() == expected
    assert 0 < (ids == -1).sum() < len(ids) and set(ids[ids != -1]) <= set(sfm.reconstruction.points3D)
    xyz = sfm.xyz(ids[ids >= 0][:3])
    assert xyz.dtype == np.float64 and xyz.shape == (3, 3)
    assert sfm.xyz(np.array([], np.int64)).shape == (0, 3)


def test_the_maps_own_pairs_and_matches_files_hold_its_verified_matches(wall_map):
    sfm, stats = wall_map
    pairs = read_pairs(sfm.path / "pairs.txt")
    assert len(pairs) == stats["pairs"]
    centres, rotations = poses_of(sfm.frames)
    names = sfm.frames["frame_id"].tolist()
    settings = json.loads((sfm.path / "map.json").read_text())["pairs"]
    expected_pairs = pairs_from_poses(centres, rotations, **settings)
    assert pairs == [(names[i], names[j]) for i, j in expected_pairs]
    total, images = 0, {i.name: i for i in sfm.reconstruction.images.values()}
    for a, b in pairs:
        m, _ = read_matches(sfm.path / "matches.h5", a, b)
        total += len(m)
        if len(m):  # a mutual matcher: each keypoint once a side, so nothing was left out
            assert len(np.unique(m[:, 0])) == len(m) == len(np.unique(m[:, 1]))
            assert m[:, 0].max() < len(images[a].points2D) and m[:, 1].max() < len(images[b].points2D)
    assert total == stats["verified_matches"] > 0
    with_matches = sum(len(read_matches(sfm.path / "matches.h5", a, b)[0]) > 0 for a, b in pairs)
    assert stats["pairs_with_verified_matches"] == with_matches and stats["frames"] == len(names) == 9
    assert stats["mean_keypoints"] == pytest.approx(sfm.frames["keypoints"].mean())
    assert stats["features"] == "sift (custom)" and stats["name"] == "day_1"


def test_hlocs_matches_file_keeps_each_keypoints_first_match_in_order(tmp_path):
    from night_pipeline.mapping.sfm_map import _write_pairs_and_matches

    # no mutual check: keypoint 2 of "a" matched twice, keypoint 7 of "b" matched by 0 and 4
    m = np.array([[2, 7], [0, 7], [2, 3], [4, 5], [1, 6]])
    _write_pairs_and_matches(tmp_path, [("a", "b")], {("a", "b"): m}, np.array([5, 8]), ["a", "b"])
    assert read_pairs(tmp_path / "pairs.txt") == [("a", "b")]
    kept, _ = read_matches(tmp_path / "matches.h5", "a", "b")
    assert sorted(kept.tolist()) == [[0, 7], [1, 6], [2, 7], [4, 5]]


def test_frame_ids_with_whitespace_get_no_hloc_files_and_a_warning(tmp_path, caplog):
    from night_pipeline.mapping.sfm_map import _write_pairs_and_matches

    m = {("a 1", "b"): np.array([[0, 0]])}
    with caplog.at_level(logging.WARNING, logger="night_pipeline.mapping.sfm_map"):
        _write_pairs_and_matches(tmp_path, [("a 1", "b")], m, np.array([1, 1]), ["a 1", "b"])
    assert not (tmp_path / "pairs.txt").exists() and not (tmp_path / "matches.h5").exists()
    assert "frame ids with whitespace" in caplog.text and "not written" in caplog.text


@pytest.fixture(scope="module")
def four_frames(wall_scene):
    return wall_scene["frames"].iloc[[0, 1, 2, 3]].reset_index(drop=True)


def test_every_build_setting_reaches_what_it_configures_and_map_json(four_frames, wall_scene, wall, tmp_path):
    retrieval = {"size": (64, 48), "cells": 4}
    settings = {
        "features": wall.FAST_SIFT,
        "matcher": {"ratio": 0.6},
        "pairs": {"max_pairs_per_frame": 1},
        "retrieval": retrieval,
        "min_points": 10,
        "progress": False,
    }
    stats = build_map(four_frames, wall_scene["root"], wall.INTRINSICS, tmp_path / "m", **settings)
    info = json.loads((tmp_path / "m" / "map.json").read_text())
    assert info["matcher"] == {"ratio": 0.6, "mutual": True}
    assert info["pairs"]["max_pairs_per_frame"] == 1
    assert info["retrieval"] == {"size": [64, 48], "cells": 4}
    assert info["features_name"] == "sift (custom)" and info["features"]["max_keypoints"] == 1500
    assert info["statistics"] == {k: v for k, v in stats.items() if k != "seconds"}
    # the statistics map_report states, from the map's own files
    pairs = read_pairs(tmp_path / "m" / "pairs.txt")
    counts = [len(read_matches(tmp_path / "m" / "matches.h5", a, b)[0]) for a, b in pairs]
    table = pd.read_parquet(tmp_path / "m" / "frames.parquet")
    assert stats["pairs_with_verified_matches"] == sum(c > 0 for c in counts) and stats["frames"] == 4
    assert stats["verified_matches"] == sum(counts) and stats["mean_keypoints"] == table["keypoints"].mean()
    assert stats["features"] == "sift (custom)" and stats["name"] == "map"
    centres, rotations = poses_of(four_frames)
    assert stats["pairs"] == len(pairs_from_poses(centres, rotations, max_pairs_per_frame=1)) < 4 * 3 / 2
    descriptors = np.load(tmp_path / "m" / "retrieval.npy")
    assert descriptors.dtype == np.float32
    for row, d in zip(four_frames.itertuples(), descriptors, strict=True):
        image = read_frame(wall_scene["root"] / row.path)
        assert np.allclose(d, global_descriptor(image, **retrieval), atol=1e-6)
    # the ratio reaches the matcher: a looser one keeps more verified matches
    loose = build_map(four_frames, wall_scene["root"], wall.INTRINSICS, tmp_path / "loose",
                      **{**settings, "matcher": {"ratio": 0.95}})  # fmt: skip
    assert loose["verified_matches"] > stats["verified_matches"]


def test_a_map_of_three_frames_is_built_and_of_two_is_refused_by_name(wall_scene, wall, tmp_path):
    """COLMAP's triangulator ignores two-view tracks: two frames give no point, so they are refused
    before any feature is extracted, three are the fewest a map is built of."""
    three = wall_scene["frames"].iloc[[2, 3, 4]]
    stats = build_map(three, wall_scene["root"], wall.INTRINSICS, tmp_path / "three", features=wall.FAST_SIFT,
                      min_points=10, progress=False)  # fmt: skip
    assert stats["frames"] == 3 and stats["registered_frames"] == 3 and stats["points3D"] >= 100
    # built again into the same folder (a user's rerun): replaced, the same map
    n = stats["points3D"]  # exactly min_points points is enough
    again = build_map(three, wall_scene["root"], wall.INTRINSICS, tmp_path / "three", features=wall.FAST_SIFT,
                      min_points=n, progress=False)  # fmt: skip
    again.pop("seconds")
    assert again == {k: v for k, v in stats.items() if k != "seconds"}
    with pytest.raises(ValueError, match=rf"of night_8 has {n} 3-D points, fewer than min_points={n + 1} .*"
                       r"check the traversal's poses, frames and mapping\.pairs"):  # fmt: skip
        build_map(three, wall_scene["root"], wall.INTRINSICS, tmp_path / "short", features=wall.FAST_SIFT,
                  min_points=n + 1, progress=False, name="night_8")  # fmt: skip
    with pytest.raises(ValueError, match=r"mapping: night_9 has 2 frame\(s\); a map needs at least 3"):
        build_map(three.iloc[:2], wall_scene["root"], wall.INTRINSICS, tmp_path / "two", name="night_9")
    assert not (tmp_path / "two").exists()
    with pytest.raises(ValueError, match=r"mapping\.build.*min_point"):
        build_map(three, wall_scene["root"], wall.INTRINSICS, tmp_path / "bad", min_point=10)


def test_the_map_build_passes_each_cameras_distortion_to_the_epipolar_check(monkeypatch, tmp_path):
    """A distorted camera's entry goes with each of its pairs (its keypoints are undistorted before
    the epipolar check); a pinhole's does not (nothing to undo)."""
    seen = []

    def spy(job, **kwargs):
        seen.append((job[3], job[4]))
        return np.zeros((0, 2), np.int64)

    frames = pd.DataFrame(
        {"frame_id": ["a", "b", "c"], "path": ["a.png", "b.png", "c.png"],
         "camera": ["radial", "pin", "radial"], "x": [0.0, 0.5, 1.0], "y": 0.0, "z": 0.0,
         "qw": 1.0, "qx": 0.0, "qy": 0.0, "qz": 0.0}
    )  # fmt: skip
    for name in frames["path"]:
        cv2.imwrite(str(tmp_path / name), np.random.default_rng(0).integers(0, 255, (60, 80, 3), np.uint8))
    radial = {"model": "SIMPLE_RADIAL", "width": 80, "height": 60, "f": 70.0, "cx": 40.0, "cy": 30.0}
    radial["k"] = -0.1
    pin = {"model": "PINHOLE", "width": 80, "height": 60, "fx": 70.0, "fy": 70.0, "cx": 40.0, "cy": 30.0}
    monkeypatch.setattr(sfm_map, "_match_map_pair", spy)
    with pytest.raises(ValueError, match="fewer than min_points"):
        build_map(frames, tmp_path, {"radial": radial, "pin": pin}, tmp_path / "m", features="orb",
                  progress=False)  # fmt: skip
    passed = {"radial": radial, "pin": None}
    cams = frames["camera"].tolist()
    expected = [(passed[cams[i]], passed[cams[j]]) for i, j in pairs_from_poses(*poses_of(frames))]
    assert len(expected) >= 2 and (radial, None) in expected
    assert seen == expected


def test_a_map_rebuilt_in_place_is_reopened_not_served_from_the_cache(wall_map, tmp_path):
    sfm, _ = wall_map
    maps = tmp_path / "maps"
    shutil.copytree(sfm.path, maps / "sift")
    (maps / MAPS_INDEX).write_text(json.dumps({"maps": ["sift"]}))
    first = SfMMaps(maps)["sift"]
    assert len(first.frames) == len(sfm.frames)
    assert SfMMaps(maps)["sift"] is first  # opened once while unchanged
    assert pickle.loads(pickle.dumps(SfMMaps(maps))).path == maps  # worker processes open it by path
    # the map rebuilt: fewer frames, a new map.json (written last, so its mtime marks the version)
    table = pd.read_parquet(maps / "sift" / "frames.parquet")
    table.iloc[:3].to_parquet(maps / "sift" / "frames.parquet", index=False)
    marker = maps / "sift" / "map.json"
    later = marker.stat().st_mtime_ns + 5_000_000_000
    os.utime(marker, ns=(later, later))
    again = SfMMaps(maps)["sift"]
    assert again is not first and len(again.frames) == 3


def test_frame_cameras_names_one_pinhole_by_the_frames_camera_or_camera():
    K = Intrinsics(80, 60, 70.0, 71.0, 40.0, 30.0)
    named = pd.DataFrame({"frame_id": ["a", "b"], "camera": ["cam0", "cam0"]})
    assert frame_cameras(named, K) == (["cam0", "cam0"], {"cam0": K.to_dict()})
    for frames in (named.drop(columns="camera"), named.assign(camera=["cam0", "cam1"])):
        assert frame_cameras(frames, K) == (["camera", "camera"], {"camera": K.to_dict()})


def test_frame_and_map_cameras_name_what_is_missing():
    entry = {"model": "PINHOLE", "width": 8, "height": 6, "fx": 7.0, "fy": 7.0, "cx": 4.0, "cy": 3.0}
    frames = pd.DataFrame({"frame_id": ["a", "b"], "camera": ["c1", "c2"]})
    with pytest.raises(ValueError, match=r"mapping: frames of several cameras need a 'camera' column"):
        frame_cameras(frames.drop(columns="camera"), {"c1": entry})
    with pytest.raises(ValueError, match=r"mapping: no camera entry for \['c2'\] \(given: \['c1'\]\)"):
        frame_cameras(frames, {"c1": entry})
    assert frame_cameras(frames, {"c1": entry, "c2": entry}) == (["c1", "c2"], {"c1": entry, "c2": entry})
    with pytest.raises(ValueError, match=r"mapping: the frames of day_1 name no camera \(column 'camera'\)"):
        map_cameras(frames.drop(columns="camera"), {"c1": entry}, "day_1")


def test_feature_confs_refuses_a_list_item_of_several_entries_and_an_empty_list():
    assert feature_confs([{"mine": "sift"}, "orb"]) == {"mine": "sift", "orb": "orb"}
    with pytest.raises(ValueError, match=r"mapping\.features: a list of distinct configuration names"):
        feature_confs([{"a": "sift", "b": "orb"}])
    with pytest.raises(ValueError, match=r"^mapping\.features names no feature configuration$"):
        feature_confs([])


def test_each_sides_keypoints_are_undistorted_before_the_epipolar_check(tmp_path):
    """Exact correspondences between a strongly distorted first view and a pinhole second view lie
    on their epipolar lines only once the first view's keypoints are undistorted."""
    from night_pipeline.formats.colmap_model import colmap_camera
    from night_pipeline.mapping.features import LocalFeatures, save_features
    from night_pipeline.mapping.matching import fundamental_from_poses
    from night_pipeline.mapping.sfm_map import _match_map_pair

    radial = {"model": "SIMPLE_RADIAL", "width": 320, "height": 240, "f": 250.0, "cx": 160.0, "cy": 120.0}
    radial["k"] = -0.3
    pin = {"model": "PINHOLE", "width": 320, "height": 240, "fx": 250.0, "fy": 250.0}
    pin.update(cx=160.0, cy=120.0)
    rng = np.random.default_rng(5)
    X = np.c_[rng.uniform(-4, 4, 60), rng.uniform(-3, 3, 60), rng.uniform(8, 12, 60)]
    turn = np.deg2rad(4.0)  # the second view turned about its vertical axis
    r1 = np.array([[np.cos(turn), 0, np.sin(turn)], [0, 1, 0], [-np.sin(turn), 0, np.cos(turn)]])
    poses = [(np.zeros(3), np.eye(3)), (np.array([1.0, 0.7, 0.0]), r1)]
    extr, pix = [], []
    for (c, r), entry in zip(poses, (radial, pin), strict=True):
        P = np.c_[r.T, -r.T @ c]
        camera = colmap_camera(entry)
        in_cam = (P @ np.c_[X, np.ones(len(X))].T).T
        extr.append(P)
        pix.append((np.array([camera.img_from_cam(p) for p in in_cam]) - 0.5).astype(np.float32))
    desc = rng.random((len(X), 128)).astype(np.float32)
    (tmp_path / "features").mkdir()
    for name, p in zip(("a.npz", "b.npz"), pix, strict=True):
        save_features(tmp_path / "features" / name, LocalFeatures(p, desc))
    K = [np.asarray(colmap_camera(e).calibration_matrix()) for e in (radial, pin)]
    F = fundamental_from_poses(K[0], K[1], extr[0], extr[1])
    options = {"out": tmp_path, "conf": "sift", "matcher": {"ratio": 0.8}, "max_epipolar_px": 0.5}
    assert len(_match_map_pair(("a.npz", "b.npz", F, radial, None), **options)) == len(X)
    assert len(_match_map_pair(("a.npz", "b.npz", F, None, None), **options)) < len(X) / 2


def test_the_reference_model_of_named_cameras_needs_one_camera_per_image_and_names_a_bad_entry():
    from night_pipeline.mapping.triangulation import reference_reconstruction

    entry = {"model": "SIMPLE_RADIAL", "width": 80, "height": 60, "f": 70.0, "cx": 40.0, "cy": 30.0, "k": 0.0}
    centres, rotations = np.zeros((2, 3)), np.stack([np.eye(3)] * 2)
    keypoints = {"a": np.zeros((0, 2)), "b": np.zeros((0, 2))}
    need = r"^reference_reconstruction: cameras by name need image_cameras, one per image$"
    for image_cameras in (None, ["c1"]):
        with pytest.raises(ValueError, match=need):
            reference_reconstruction(["a", "b"], centres, rotations, {"c1": entry}, keypoints,
                                     image_cameras=image_cameras)  # fmt: skip
    rec = reference_reconstruction(["a", "b"], centres, rotations, {"c2": entry, "c1": entry}, keypoints,
                                   image_cameras=["c2", "c1"])  # fmt: skip
    # camera ids follow the sorted names: c1 is 1, c2 is 2
    assert {i.name: i.camera_id for i in rec.images.values()} == {"a": 2, "b": 1}
    bad = {k: v for k, v in entry.items() if k != "k"}
    with pytest.raises(ValueError, match="camera 'c1'"):
        reference_reconstruction(
            ["a", "b"], centres, rotations, {"c1": bad}, keypoints, image_cameras=["c1", "c1"]
        )


def test_an_unknown_triangulation_setting_is_named_with_its_block():
    import pycolmap

    from night_pipeline.mapping.triangulation import triangulate

    with pytest.raises(ValueError, match=r"\['min_angle'\] for mapping\.build\.triangulation;"):
        triangulate(pycolmap.Reconstruction(), {}, {}, min_angle=1.0)


def _pose_table(n: int) -> pd.DataFrame:
    """``n`` frames at x = 0..n-1 facing along +z (identity rotation), pose columns as objects."""
    pose = {"y": 0.0, "z": 0.0, "qw": 1.0, "qx": 0.0, "qy": 0.0, "qz": 0.0}
    rows = [{"frame_id": f"f{i}", "x": float(i), **pose} for i in range(n)]
    return pd.DataFrame(rows).astype({c: object for c in sfm_map.POSE_COLUMNS})


def test_poses_of_reads_pose_columns_of_any_dtype_as_float():
    frames = _pose_table(3)
    frames["x"] = ["0", "1.5", "2"]  # e.g. a CSV column read as text
    centres, rotations = poses_of(frames)
    assert centres.dtype == np.float64 and centres.tolist() == [[0, 0, 0], [1.5, 0, 0], [2, 0, 0]]
    assert rotations.shape == (3, 3, 3) and np.array_equal(rotations, np.broadcast_to(np.eye(3), (3, 3, 3)))


def test_poses_of_names_the_missing_pose_columns():
    with pytest.raises(ValueError, match=r"^mapping: the frame table lacks pose column\(s\) \['qw', 'qz'\]$"):
        poses_of(_pose_table(2).drop(columns=["qz", "qw"]))


def test_poses_of_counts_the_frames_without_a_pose_and_names_the_first_five():
    frames = _pose_table(9)
    # frame 0 keeps its pose (a whole-table check would name it); six frames lack one value each
    for i, column in zip([1, 2, 4, 5, 7, 8], ["x", "qw", "z", "qx", "y", "qz"], strict=True):
        frames.loc[i, column] = None if i % 2 else np.nan
    with pytest.raises(
        ValueError, match=r"^mapping: 6 frame\(s\) without a pose, e.g. \['f1', 'f2', 'f4', 'f5', 'f7'\]$"
    ):
        poses_of(frames)
