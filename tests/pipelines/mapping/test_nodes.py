"""The mapping node on the wall scene with the test profile's parameters: one map per feature
configuration of ``mapping.features`` (SIFT and ALIKED + LightGlue), saved as ``sfm_maps``."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest
from tests.support import stage_plan_running_all

from night_pipeline.datasets.sfm_maps_dataset import SfMMapsDataset
from night_pipeline.mapping.sfm_map import SfMMaps
from night_pipeline.pipelines.mapping.nodes import build_day_maps

PLAN = stage_plan_running_all()

CAMERAS = {
    "cam0": {
        "model": "PINHOLE",
        "width": 320,
        "height": 240,
        "fx": 277.128,
        "fy": 277.128,
        "cx": 160.0,
        "cy": 120.0,
    }
}


@pytest.fixture
def mapping_params(test_parameters, wall_scene):
    params = copy.deepcopy(test_parameters["mapping"])
    params["raw_root"] = str(wall_scene["root"])
    return params


def test_build_day_maps_maps_the_reference_traversal_once_per_feature_configuration(
    wall_scene, mapping_params, tmp_path
):
    assert mapping_params["features"] == [
        "sift",
        {"aliked_lightglue": {"base": "aliked_lightglue", "max_keypoints": 128}},
    ]  # the test profile's: SIFT, and ALIKED + LightGlue at 128 keypoints a frame
    other = wall_scene["frames"].assign(traversal="day_2", frame_id=lambda d: "x" + d["frame_id"])
    frame_index = pd.concat([wall_scene["frames"].iloc[::-1], other], ignore_index=True)
    maps, report = build_day_maps(frame_index, CAMERAS, PLAN, mapping_params)
    assert isinstance(maps, SfMMaps) and list(maps) == ["sift", "aliked_lightglue"]
    assert list(report["maps"]) == ["sift", "aliked_lightglue"]
    # the report's top level is the first map's (the report's map section reads it)
    assert report["traversal"] == "day_1" and report["name"] == "day_1 (sift)"
    assert report["points3D"] == report["maps"]["sift"]["points3D"]
    for name, r in report["maps"].items():
        assert r["registered_frames"] == 9 and r["points3D"] >= mapping_params["build"]["min_points"], name
        assert sorted(maps[name].frames["frame_id"]) == sorted(wall_scene["frames"]["frame_id"])
    learned = maps["aliked_lightglue"]
    assert (
        learned.info["features"]["detector"] == "aliked" and learned.info["features"]["max_keypoints"] == 128
    )
    assert learned.frames["keypoints"].max() == 128
    assert maps["sift"].info["features"]["detector"] == "sift"
    built = maps.path
    dataset = SfMMapsDataset(str(tmp_path / "06_models" / "day_maps"))
    dataset.save(maps)
    assert not built.exists(), "the temporary build folder is moved into the catalog's place"
    assert (tmp_path / "06_models" / "day_maps").stat().st_mode & 0o055 == 0o055, (
        "readable like other outputs"
    )
    loaded = dataset.load()
    assert list(loaded) == ["sift", "aliked_lightglue"]
    for name in loaded:
        assert loaded[name].reconstruction.num_points3D() == report["maps"][name]["points3D"]
        assert np.allclose(loaded[name].frames.sort_values("frame_id")["x"], np.arange(0.0, 8.5, 1.0))


def test_build_day_maps_names_a_missing_camera_and_an_unknown_traversal(wall_scene, mapping_params):
    with pytest.raises(ValueError, match=r"camera 'cam0' of day_1 is missing from cameras.json"):
        build_day_maps(wall_scene["frames"], {"cam9": CAMERAS["cam0"]}, PLAN, mapping_params)
    with pytest.raises(ValueError, match=r"mapping.traversal: 'day_9' has no frames"):
        build_day_maps(wall_scene["frames"], CAMERAS, PLAN, {**mapping_params, "traversal": "day_9"})
