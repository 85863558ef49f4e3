"""The mapping node on the wall scene with the test profile's parameters."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest
from tests.support import stage_plan_running_all

from night_pipeline.datasets.sfm_map_dataset import SfMMapDataset
from night_pipeline.pipelines.mapping.nodes import build_day_map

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
def mapping_params(test_parameters, wall_scene, wall):
    params = copy.deepcopy(test_parameters["mapping"])
    params["raw_root"] = str(wall_scene["root"])
    params["build"]["features"] = wall.FAST_SIFT
    return params


def test_build_day_map_maps_the_reference_traversal_only(wall_scene, mapping_params, tmp_path):
    other = wall_scene["frames"].assign(traversal="day_2", frame_id=lambda d: "x" + d["frame_id"])
    frame_index = pd.concat([wall_scene["frames"].iloc[::-1], other], ignore_index=True)
    sfm, report = build_day_map(frame_index, CAMERAS, PLAN, mapping_params)
    assert report["traversal"] == "day_1" and report["registered_frames"] == 9
    assert report["points3D"] >= mapping_params["build"]["min_points"]
    assert sorted(sfm.frames["frame_id"]) == sorted(wall_scene["frames"]["frame_id"])
    dataset = SfMMapDataset(str(tmp_path / "06_models" / "day_map"))
    dataset.save(sfm)
    assert not sfm.path.exists(), "the temporary build folder is moved into the catalog's place"
    assert (tmp_path / "06_models" / "day_map").stat().st_mode & 0o055 == 0o055, "readable like other outputs"
    loaded = dataset.load()
    assert loaded.reconstruction.num_points3D() == report["points3D"]
    assert np.allclose(loaded.frames.sort_values("frame_id")["x"], np.arange(0.0, 8.5, 1.0))


def test_build_day_map_names_a_missing_camera_and_an_unknown_traversal(wall_scene, mapping_params):
    with pytest.raises(ValueError, match=r"camera 'cam0' of day_1 is missing from cameras.json"):
        build_day_map(wall_scene["frames"], {"cam9": CAMERAS["cam0"]}, PLAN, mapping_params)
    with pytest.raises(ValueError, match=r"mapping.traversal: 'day_9' has no frames"):
        build_day_map(wall_scene["frames"], CAMERAS, PLAN, {**mapping_params, "traversal": "day_9"})
