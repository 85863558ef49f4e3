"""Known answers for the map's steps: pairs from poses, matching, the epipolar check, triangulation."""

from __future__ import annotations

import numpy as np
import pytest

from night_pipeline.geometry import camera_rotation
from night_pipeline.mapping.matching import epipolar_errors, fundamental_from_poses, match_descriptors
from night_pipeline.mapping.pairs import pairs_from_poses
from night_pipeline.mapping.sfm_map import build_map


def test_pairs_keep_near_cameras_looking_the_same_way():
    centres = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [9, 0, 0], [1.5, 0, 0]], float)
    rotations = np.stack([camera_rotation(0.0)] * 4 + [camera_rotation(np.pi / 2)])
    pairs = pairs_from_poses(centres, rotations, max_distance_m=2.5, max_angle_deg=30)
    # camera 3 is too far, camera 4 looks 90 degrees away
    assert pairs == [(0, 1), (0, 2), (1, 2)]
    assert pairs_from_poses(
        centres, rotations, max_distance_m=2.5, max_angle_deg=30, max_pairs_per_frame=1
    ) == [(0, 1), (1, 2)]
    assert pairs_from_poses(centres, rotations, max_distance_m=2.5, max_angle_deg=30, min_distance_m=1.5) == [
        (0, 2)
    ]


def test_mutual_ratio_matching_finds_a_permutation_and_drops_ambiguous_descriptors():
    rng = np.random.default_rng(0)
    d0 = rng.random((50, 128)).astype(np.float32)
    perm = rng.permutation(50)
    d1 = d0[perm] + rng.normal(0, 0.01, (50, 128)).astype(np.float32)
    m = match_descriptors(d0, d1, ratio=0.8)
    assert len(m) == 50 and np.array_equal(perm[m[:, 1]], m[:, 0])
    # two near-equal candidates: not distinctive, the ratio test drops the match, plain MNN keeps it
    q = d0[:1]
    twins = np.vstack([q + 0.010, q - 0.011, d0[1:]])
    assert len(match_descriptors(q, twins, ratio=0.8)) == 0
    assert match_descriptors(q, twins, ratio=1.0).tolist() == [[0, 0]]
    binary = rng.integers(0, 256, (30, 32), dtype=np.uint8)
    mb = match_descriptors(binary, binary[::-1].copy(), ratio=0.8)
    assert np.array_equal(mb[:, 1], 29 - mb[:, 0]) and len(mb) == 30


def test_epipolar_errors_are_zero_for_true_correspondences_and_not_for_shifted_ones(wall):
    rng = np.random.default_rng(1)
    X = np.c_[rng.uniform(-3, 3, 40), np.full(40, wall.WALL_Y), rng.uniform(0, 3, 40)]
    poses = [wall.pose_at(0.0), wall.pose_at(1.0)]
    K = wall.INTRINSICS.matrix
    pix, extr = [], []
    for c, r in poses:
        P = np.c_[r.T, -r.T @ c]
        uvw = (K @ P @ np.c_[X, np.ones(40)].T).T
        pix.append(uvw[:, :2] / uvw[:, 2:])
        extr.append(P)
    F = fundamental_from_poses(K, K, extr[0], extr[1])
    assert epipolar_errors(F, pix[0], pix[1]).max() < 1e-6
    # cameras move along x, so epipolar lines are horizontal: a vertical shift is an error of itself
    assert np.allclose(epipolar_errors(F, pix[0], pix[1] + [0, 5.0]), 5.0, atol=0.05)


def test_triangulated_points_lie_on_the_facade(wall_map, wall):
    sfm, stats = wall_map
    xyz = np.array([p.xyz for p in sfm.reconstruction.points3D.values()])
    assert stats["registered_frames"] == 9 and stats["points3D"] == len(xyz) > 500
    depth_error = np.abs(xyz[:, 1] - wall.WALL_Y) / wall.WALL_Y
    assert np.mean(depth_error <= 0.01) >= 0.98, "points within 1 % of their depth"
    assert np.median(depth_error) < 0.002
    # the poses are held fixed: every map image keeps its known centre
    for image in sfm.reconstruction.images.values():
        row = sfm.frames[sfm.frames["frame_id"] == image.name].iloc[0]
        assert np.allclose(image.projection_center(), row[["x", "y", "z"]].to_numpy(float), atol=1e-9)
    assert stats["mean_reprojection_error_px"] < 0.5


def test_a_map_with_too_few_points_names_the_traversal_and_the_count(wall_scene, wall, tmp_path):
    with pytest.raises(ValueError, match=r"map of day_1 has \d+ 3-D points, fewer than min_points=100000"):
        build_map(
            wall_scene["frames"],
            wall_scene["root"],
            wall.INTRINSICS,
            tmp_path / "m",
            features={"base": "sift", "max_keypoints": 200},
            min_points=100_000,
            progress=False,
            name="day_1",
        )


def test_map_frames_of_another_size_are_named(wall_scene, wall, tmp_path):
    small = type(wall.INTRINSICS)(160, 120, 150.0, 150.0, 80.0, 60.0)
    with pytest.raises(
        ValueError, match=r"map frame day_1_00000 .* is 320x240 px, the map's camera is 160x120"
    ):
        build_map(wall_scene["frames"], wall_scene["root"], small, tmp_path / "m", progress=False)


def test_the_same_frames_give_the_same_map_files(wall_scene, wall_map, wall, tmp_path):
    sfm, _ = wall_map
    build_map(
        wall_scene["frames"],
        wall_scene["root"],
        wall.INTRINSICS,
        tmp_path / "again",
        features={"base": "sift", "max_keypoints": 1500},
        min_points=100,
        progress=False,
        name="day_1",
    )
    for rel in ("map.json", "retrieval.npy", "model/points3D.bin", "model/images.bin", "features/000004.npz"):
        assert (tmp_path / "again" / rel).read_bytes() == (sfm.path / rel).read_bytes(), rel


def test_a_map_pickles_as_its_path_and_opens_once_per_process(wall_map):
    import pickle

    sfm, _ = wall_map
    first, second = pickle.loads(pickle.dumps(sfm)), pickle.loads(pickle.dumps(sfm))
    assert first is second and first.path == sfm.path and first is not sfm
    assert first.reconstruction.num_points3D() == sfm.reconstruction.num_points3D()


def test_map_pairs_drop_matches_off_the_known_epipolar_line(wall, tmp_path):
    from night_pipeline.mapping.features import LocalFeatures, save_features
    from night_pipeline.mapping.sfm_map import _match_map_pair

    rng = np.random.default_rng(3)
    X = np.c_[rng.uniform(-3, 3, 20), np.full(20, wall.WALL_Y), rng.uniform(0, 3, 20)]
    K = wall.INTRINSICS.matrix
    extr, pix = [], []
    for c, r in (wall.pose_at(0.0), wall.pose_at(1.0)):
        P = np.c_[r.T, -r.T @ c]
        uvw = (K @ P @ np.c_[X, np.ones(20)].T).T
        extr.append(P)
        pix.append((uvw[:, :2] / uvw[:, 2:] - 0.5).astype(np.float32))  # OpenCV coordinates
    pix[1][:5, 1] += 12.0  # five matches moved 12 px off their epipolar lines
    desc = rng.random((20, 128)).astype(np.float32)
    (tmp_path / "features").mkdir()
    save_features(tmp_path / "features" / "a.npz", LocalFeatures(pix[0], desc))
    save_features(tmp_path / "features" / "b.npz", LocalFeatures(pix[1], desc))
    F = fundamental_from_poses(K, K, extr[0], extr[1])
    job = ("a.npz", "b.npz", F, None, None)  # pinhole cameras: nothing to undistort
    kept = _match_map_pair(job, out=tmp_path, conf="sift", matcher={"ratio": 0.8}, max_epipolar_px=4.0)
    assert sorted(kept[:, 0].tolist()) == list(range(5, 20))
