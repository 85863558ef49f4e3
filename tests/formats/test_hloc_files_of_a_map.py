"""hloc's files at the map's seams (issue 33): a map's features, pairs and verified matches
exported in hloc's layout triangulate, through pycolmap as hloc's ``triangulation.py`` does, to
the map's own points; and a features file in hloc's layout is a feature configuration, so a map
and its queries can use features hloc extracted."""

from __future__ import annotations

import numpy as np
import pytest

from night_pipeline.formats.hloc_h5 import (
    export_map,
    features_of_image,
    image_name,
    main,
    read_features,
    read_matches,
    read_pairs,
    write_features,
)
from night_pipeline.mapping.features import check_matchable, extract, load_features, to_colmap
from night_pipeline.mapping.localize import NOT_IN_FEATURES_FILE, Query, localize_query
from night_pipeline.mapping.sfm_map import SfMMap, build_map, poses_of
from night_pipeline.mapping.triangulation import reference_reconstruction, triangulate


def test_a_maps_hloc_files_triangulate_to_its_own_points(wall_map, tmp_path):
    sfm, stats = wall_map
    assert main([str(sfm.path), str(tmp_path / "hloc")]) == 0
    out = tmp_path / "hloc"
    ids = sfm.frames["frame_id"].tolist()
    features = read_features(out / "features.h5")
    assert sorted(features) == sorted(ids)
    for fid in ids:
        own = sfm.features(fid)
        assert np.array_equal(features[fid].points, own.points)
        assert np.array_equal(features[fid].descriptors, own.descriptors)
    pairs = read_pairs(out / "pairs-db.txt")
    assert len(pairs) == stats["pairs"]
    matches = {}
    for a, b in pairs:
        m, scores = read_matches(out / "matches.h5", a, b)
        if len(m):
            matches[(a, b)] = m
        assert (scores == 1.0).all()
    assert sum(len(m) for m in matches.values()) == stats["verified_matches"]
    # hloc's triangulation on these files: the model's poses, the files' keypoints (+0.5) and matches
    centres, rotations = poses_of(sfm.frames)
    keypoints = {fid: to_colmap(features[fid].points) for fid in ids}
    reference = reference_reconstruction(ids, centres, rotations, sfm.intrinsics, keypoints)
    rec = triangulate(reference, keypoints, matches)
    assert rec.num_points3D() == sfm.reconstruction.num_points3D() == stats["points3D"]


def test_a_query_localized_from_its_exported_files_as_hloc_would_gets_the_projects_pose(
    wall_map, wall_scene, wall, tmp_path
):
    """hloc's localize_sfm on the exported files — the query's matches to its retrieved map
    frames, through each map keypoint's 3-D point, into pycolmap's absolute pose — gives the pose
    the project's own localization gives."""
    from night_pipeline.mapping.localize import estimate_pose

    sfm, _ = wall_map
    out = tmp_path / "hloc"
    query = wall.frame_table(wall_scene["root"], wall_scene["texture"], [3.5], "query_hloc").iloc[0]
    path = wall_scene["root"] / query["path"]
    assert main([str(sfm.path), str(out), "--queries", str(path), "--k", "3"]) == 0
    name = path.name
    pairs = read_pairs(out / "pairs-query.txt")
    assert [a for a, _ in pairs] == [name] * 3
    q = read_features(out / "features.h5", [name])[name]
    images = {image.name: image for image in sfm.reconstruction.images.values()}
    found = set()
    for _, fid in pairs:
        m, _ = read_matches(out / "matches-query.h5", name, fid)
        points2D = images[fid].points2D
        found |= {(int(i), points2D[int(j)].point3D_id) for i, j in m if points2D[int(j)].has_point3D()}
    q_idx, p_ids = (np.array(v) for v in zip(*sorted(found), strict=True))
    xyz = np.array([sfm.reconstruction.points3D[int(i)].xyz for i in p_ids])
    pose = {"max_error_px": 8.0, "min_matches": 8, "min_inliers": 8}
    from_files = estimate_pose(to_colmap(q.points[q_idx]), xyz, sfm, **pose)
    centre = (float(query["x"]), float(query["y"]), float(query["z"]))
    (own,) = localize_query(Query(query["frame_id"], "day as is", None, centre, path=str(path)), sfm,
                            retrievals=["global"], k=3, pose=pose)  # fmt: skip
    assert own["status"] == from_files.status == "localized"
    assert own["inliers"] == from_files.inliers
    assert np.allclose([own[c] for c in ("x", "y", "z", "qw", "qx", "qy", "qz")], from_files.pose, atol=1e-9)
    assert np.linalg.norm(np.array(from_files.pose[:3]) - centre) < 0.05


def test_an_old_map_without_its_matches_is_named(wall_map, tmp_path):
    import shutil

    sfm, _ = wall_map
    old = tmp_path / "old"
    shutil.copytree(sfm.path, old, ignore=shutil.ignore_patterns("matches.h5"))
    with pytest.raises(ValueError, match=r"old: no \['matches.h5'\] \(a map built before"):
        export_map(old, tmp_path / "hloc")


def _features_file(wall_scene, wall, path, extra=None) -> str:
    """SIFT features of the wall scene's day frames (and ``extra`` frames) named as hloc names
    images extracted from each traversal's folder: ``cam0/<frame>.png``."""
    import cv2

    frames = wall_scene["frames"] if extra is None else extra
    feats, sizes = {}, {}
    for rel in frames["path"]:
        name = rel.split("/", 1)[1]
        feats[name] = extract(cv2.imread(str(wall_scene["root"] / rel), cv2.IMREAD_GRAYSCALE), wall.FAST_SIFT)
        sizes[name] = feats[name].image_size
    if extra is not None:  # and the map frames'
        for name, f in read_features(path).items():
            feats[name], sizes[name] = f, f.image_size
    write_features(path, feats, sizes)
    return str(path)


def test_a_features_file_is_a_feature_configuration_for_the_map_and_its_queries(
    wall_scene, wall_map, wall, tmp_path
):
    sift_map, sift_stats = wall_map
    h5 = tmp_path / "feats-sift.h5"
    _features_file(wall_scene, wall, h5)
    query_frames = wall.frame_table(wall_scene["root"], wall_scene["texture"], [4.5], "query_h5")
    _features_file(wall_scene, wall, h5, extra=query_frames)
    conf = {"detector": "hloc_h5", "path": str(h5), "descriptors": "float"}
    frames, root = wall_scene["frames"], wall_scene["root"]
    stats = build_map(frames, root, wall.INTRINSICS, tmp_path / "m", features=conf, min_points=100,
                      progress=False, name="day_1")  # fmt: skip
    # the very keypoints and descriptors the SIFT map extracted: the very same map
    assert (stats["points3D"], stats["verified_matches"]) == (
        sift_stats["points3D"],
        sift_stats["verified_matches"],
    )
    sfm = SfMMap(tmp_path / "m")
    first = sfm.frames["frame_id"].iloc[0]
    assert np.array_equal(
        sfm.features(first).points, load_features(sift_map.path / "features" / "000000.npz").points
    )
    q = query_frames.iloc[0]
    path = str(wall_scene["root"] / q["path"])
    centre = (float(q["x"]), float(q["y"]), float(q["z"]))
    (raw,) = localize_query(Query(q["frame_id"], "night as is", None, centre, path=path), sfm,
                            retrievals=["oracle"], k=3)  # fmt: skip
    assert raw["status"] == "localized"
    assert np.linalg.norm(np.array([raw[c] for c in "xyz"], float) - centre) < 0.05
    # the same pixels given as an image only (a converted input): not in the file, a failure
    image = wall.render(wall_scene["texture"], *wall.pose_at(4.5))
    (converted,) = localize_query(Query(q["frame_id"], "night → clahe", None, centre, image=image), sfm,
                                  retrievals=["oracle"], k=3)  # fmt: skip
    assert converted["status"] == "failed" and converted["reason"] == NOT_IN_FEATURES_FILE
    with pytest.raises(
        ValueError, match=r"has hloc_h5 \(custom\) features \(float descriptors\); the map's are orb"
    ):
        check_matchable(conf, "orb", "a query")


def test_an_image_is_found_by_the_end_of_its_path_or_named(wall_scene, wall, tmp_path):
    h5 = tmp_path / "f.h5"
    _features_file(wall_scene, wall, h5)
    fid = wall_scene["frames"]["frame_id"].iloc[2]
    assert image_name(h5, f"/anywhere/day_1/cam0/{fid}.png") == f"cam0/{fid}.png"
    assert image_name(h5, f"{fid}.png") == f"cam0/{fid}.png"
    with pytest.raises(ValueError, match=r"f.h5: no image whose name 'day_1/cam1/x.png' ends with"):
        image_name(h5, "day_1/cam1/x.png")
    with pytest.raises(
        ValueError, match=rf"cam0/{fid}.png was extracted from a 320x240 image, this one is 160x120"
    ):
        features_of_image(h5, f"day_1/cam0/{fid}.png", (160, 120))
    with pytest.raises(ValueError, match=r"an image without a name has no entry"):
        extract(
            np.zeros((240, 320), np.uint8), {"detector": "hloc_h5", "path": str(h5), "descriptors": "float"}
        )
    with pytest.raises(ValueError, match=r"a features file needs path .* and descriptors in"):
        extract(
            np.zeros((240, 320), np.uint8), {"detector": "hloc_h5", "path": str(h5), "descriptors": "sift"}
        )
