"""One map per feature configuration: a learned map of the wall scene localizes a view at a known
pose, the maps' folder and dataset, and features of another descriptor family refused."""

from __future__ import annotations

import numpy as np
import pytest

from night_pipeline.datasets.sfm_maps_dataset import SfMMapsDataset
from night_pipeline.geometry import quaternion_to_rotation, rotation_angle_deg
from night_pipeline.mapping import localize as loc
from night_pipeline.mapping.features import check_matchable, extract
from night_pipeline.mapping.sfm_map import MAPS_INDEX, SfMMaps, build_maps, feature_confs

ALIKED_SMALL = {"base": "aliked_lightglue", "max_keypoints": 384}


@pytest.fixture(scope="module")
def wall_maps(wall_scene, wall, tmp_path_factory):
    out = tmp_path_factory.mktemp("wall_maps") / "maps"
    confs = {"sift": wall.FAST_SIFT, "aliked_lightglue": ALIKED_SMALL}
    reports = build_maps(
        wall_scene["frames"],
        wall_scene["root"],
        wall.INTRINSICS,
        out,
        confs,
        min_points=100,
        progress=False,
        name="day_1",
    )
    return SfMMaps(out), reports


def test_a_learned_map_localizes_a_view_at_a_known_pose(wall_maps, wall):
    maps, reports = wall_maps
    sfm = maps["aliked_lightglue"]
    assert sfm.info["features"]["detector"] == "aliked" and sfm.info["matcher"] is not None
    assert reports["aliked_lightglue"]["registered_frames"] == 9
    assert reports["aliked_lightglue"]["points3D"] >= 300
    centre, rotation = wall.pose_at(3.3, y=0.4, heading_deg=93.0)
    query = extract(wall.render(wall.texture(0), centre, rotation), ALIKED_SMALL)
    res = loc.localize(query, sfm, loc.retrieve_nearest(sfm, centre, 3))
    assert res.status == "localized" and res.inliers > 100, res
    assert np.linalg.norm(np.array(res.pose[:3]) - centre) < 0.05
    assert rotation_angle_deg(quaternion_to_rotation(np.array(res.pose[3:])), rotation) < 0.5


def test_the_maps_folder_holds_one_map_per_configuration_in_order(wall_maps, tmp_path):
    maps, reports = wall_maps
    assert list(maps) == ["sift", "aliked_lightglue"] == list(reports)
    assert maps["sift"].info["features"]["detector"] == "sift"
    assert reports["sift"]["name"] == "day_1 (sift)"
    with pytest.raises(KeyError, match="no map of feature configuration 'orb'"):
        maps["orb"]
    # the catalog's dataset swaps the finished folder in and opens it lazily
    ds = SfMMapsDataset(str(tmp_path / "06_models" / "day_maps"))
    assert (maps.path / MAPS_INDEX).is_file()
    import shutil

    built = tmp_path / "built"
    shutil.copytree(maps.path, built)
    ds.save(SfMMaps(built))
    loaded = ds.load()
    assert list(loaded) == ["sift", "aliked_lightglue"]
    assert loaded["aliked_lightglue"].reconstruction.num_points3D() == reports["aliked_lightglue"]["points3D"]


def test_features_of_another_descriptor_family_are_refused(wall_maps, wall):
    maps, _ = wall_maps
    learned_map = maps["aliked_lightglue"].info["features"]
    with pytest.raises(
        ValueError, match=r"q1 has sift \(custom\) features \(float descriptors\); the map's are aliked"
    ):
        check_matchable(wall.FAST_SIFT, learned_map, "q1")
    with pytest.raises(ValueError, match=r"has disk_lightglue features \(disk descriptors\).*\(aliked\)"):
        check_matchable("disk_lightglue", learned_map, "q1")  # LightGlue's ALIKED weights differ from DISK's
    check_matchable(ALIKED_SMALL, learned_map, "q1")  # same family: no error
    # pycolmap's RootSIFT against OpenCV's SIFT: no nearest neighbour in common
    with pytest.raises(ValueError, match=r"has sift_hloc features \(rootsift descriptors\)"):
        check_matchable("sift_hloc", maps["sift"].info["features"], "q1")


def test_feature_confs_names_each_configuration_and_refuses_bad_lists():
    assert feature_confs("sift") == {"sift": "sift"}
    both = {"sift": "sift", "aliked_lightglue": "aliked_lightglue"}
    assert feature_confs(["sift", "aliked_lightglue"]) == both
    # a profile's list may name a configuration of its own as a one-entry dict
    small = [{"aliked_lightglue": ALIKED_SMALL}, "sift"]
    assert feature_confs(small) == {"aliked_lightglue": ALIKED_SMALL, "sift": "sift"}
    with pytest.raises(ValueError, match="distinct"):
        feature_confs(["sift", {"sift": ALIKED_SMALL}])
    with pytest.raises(ValueError, match="distinct"):
        feature_confs(["sift", "sift"])
    with pytest.raises(ValueError, match="unknown feature configuration 'surf'"):
        feature_confs(["surf"])
    with pytest.raises(ValueError, match="no folder name"):
        feature_confs({"a/b": "sift"})
    with pytest.raises(ValueError, match="names no feature configuration"):
        feature_confs([])


def test_a_configuration_names_its_own_map_pairs(wall_scene, wall, tmp_path):
    # map_pairs in a feature configuration updates mapping.build.pairs for that map only
    few = {**wall.FAST_SIFT, "map_pairs": {"max_pairs_per_frame": 1}}
    reports = build_maps(
        wall_scene["frames"],
        wall_scene["root"],
        wall.INTRINSICS,
        tmp_path / "maps",
        {"all": wall.FAST_SIFT, "few": few},
        pairs={"max_pairs_per_frame": 4},
        min_points=10,
        progress=False,
    )
    maps = SfMMaps(tmp_path / "maps")
    assert maps["all"].info["pairs"]["max_pairs_per_frame"] == 4
    assert maps["few"].info["pairs"]["max_pairs_per_frame"] == 1
    assert reports["few"]["pairs"] < reports["all"]["pairs"]
    assert reports["few"]["registered_frames"] == reports["all"]["registered_frames"] == 9
    assert "aliked_nn_fast" in feature_confs(["sift", "aliked_nn_fast"])
