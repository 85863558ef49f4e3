"""The mapping node on a drive whose map traversal lacks poses: the stage plan says "SfM from
images", the node reconstructs the traversal from its images (pycolmap's incremental mapping,
``mapping.sfm``), aligned to its GPS fixes, its poses where some frames have them, or scale-free,
and the maps load and localize as ``sfm_maps`` built from known poses do."""

from __future__ import annotations

import copy
import json

import numpy as np
import pandas as pd
import pytest

from night_pipeline.datasets.sfm_maps_dataset import SfMMapsDataset
from night_pipeline.formats.hloc_h5 import read_pairs
from night_pipeline.mapping.localize import Query, localize_query
from night_pipeline.mapping.sfm_from_images import umeyama
from night_pipeline.mapping.sfm_map import SfMMaps
from night_pipeline.pipelines.mapping.nodes import build_day_maps
from night_pipeline.pipelines.synthetic.nodes import (
    build_synthetic_world,
    describe_cameras,
    plan_synthetic_traversals,
    render_synthetic_frames,
    validate_synthetic_parameters,
)
from night_pipeline.stages import POSE_COLUMNS, StageSkipped, plan_stages

POSE = list(POSE_COLUMNS)


@pytest.fixture(scope="module")
def unposed_drive(tmp_path_factory, test_parameters):
    """20 day frames about 1 m apart (320 x 256 px) as a frame index whose poses are NaN (GPS
    fixes kept, 3 m noise), the truth aside."""
    params = copy.deepcopy(test_parameters["synthetic"])
    params["raw_root"] = str(tmp_path_factory.mktemp("sfm_node") / "raw")
    params["image"].update(width=320, height=256)
    params["world"].update(route_length_m=20.0, texture_px_per_m=32.0)
    day, night = params["traversals"][0], params["traversals"][2]
    params["traversals"] = [dict(day, speed_mps=10.0), dict(night, speed_mps=10.0)]
    spec = validate_synthetic_parameters(params)
    world = build_synthetic_world(spec)
    _, metadata, _, _ = render_synthetic_frames(spec, world, plan_synthetic_traversals(spec, world))
    truth = metadata["day_1"].rename(columns={"file": "path"}).assign(traversal="day_1", gps_valid=True)
    frame_index = truth.assign(**dict.fromkeys(POSE, np.nan))
    cameras = {name: describe_cameras(params)[name] for name in truth["camera"].unique()}
    return params["raw_root"], frame_index, truth, cameras


@pytest.fixture
def sfm_params(test_parameters, unposed_drive):
    params = copy.deepcopy(test_parameters["mapping"])
    params["raw_root"] = unposed_drive[0]
    params["features"] = ["sift_dark"]  # SIFT on CLAHE frames: a few seconds for 120 pairs
    return params


def _plan(frame_index: pd.DataFrame, **settings) -> dict:
    split = pd.DataFrame({"frame_id": frame_index["frame_id"], "split": "test"})
    return plan_stages(frame_index, {}, split, map_traversal="day_1", **settings)


def _similarity_errors(sfm, truth: pd.DataFrame) -> np.ndarray:
    """Each map camera's distance from its true centre after the least-squares similarity."""
    frames = sfm.frames.set_index("frame_id")
    true = truth.set_index("frame_id").loc[frames.index, ["x", "y", "z"]].to_numpy(float)
    mapped = frames[["x", "y", "z"]].to_numpy(float)
    return np.linalg.norm(umeyama(mapped, true).apply(mapped) - true, axis=1)


def test_a_day_traversal_without_poses_gets_a_map_from_its_images(unposed_drive, sfm_params, tmp_path):
    root, frame_index, truth, cameras = unposed_drive
    left_out = _plan(frame_index)  # mapping.sfm not enabled: left out, as before
    assert left_out["mapping"]["runs"] is False and "camera pose" in left_out["mapping"]["reason"]
    plan = _plan(frame_index, map_from_images=True)
    assert plan["mapping"]["runs"] is True and plan["mapping"]["reason"] is None
    assert plan["mapping"]["method"] == "sfm_from_images"
    assert plan["mapping"]["how"] == "SfM from images (aligned to the GPS fixes of 20 of 20 frames)"

    maps, report = build_day_maps(frame_index, cameras, plan, sfm_params)
    assert isinstance(maps, SfMMaps) and list(maps) == ["sift_dark"]
    assert report["traversal"] == "day_1" and report["method"] == "sfm_from_images"
    assert report["placed"] == plan["mapping"]["how"] and report["positions"] == "gps"
    assert report["images"] == 20 and report["registered_frames"] == 20 and report["registered_share"] == 1.0
    assert report["aligned_to"] == 20 and report["maps"]["sift_dark"]["registered_share"] == 1.0
    # aligned to fixes 3 m off (correlated noise): the error against the fixes is about that
    # (measured 2.2 m median, 4.1 m at most)
    assert 0.3 < report["aligned_median_error_m"] < 10.0
    sfm = maps["sift_dark"]
    assert sorted(sfm.frames["frame_id"]) == sorted(frame_index["frame_id"])  # named by frame_id
    assert sfm.info["scale_free"] is False and sfm.info["camera"] == {
        k: (float(v) if k not in ("model", "width", "height") else v)
        for k, v in cameras["cam0"].items()
        if k in ("model", "width", "height", "fx", "fy", "cx", "cy")
    }  # cameras.json's camera, kept as given
    # the similarity-aligned camera error against the truth: measured 0.029 m median, 0.054 m max
    # (conf/base's retrieval pairs, 10 a frame: 120 pairs)
    errors = _similarity_errors(sfm, truth)
    assert np.median(errors) < 0.5 and errors.max() < 1.0

    # saved and loaded as the catalog's sfm_maps, then localized as a map of known poses is
    dataset = SfMMapsDataset(str(tmp_path / "06_models" / "day_maps"))
    dataset.save(maps)
    loaded = dataset.load()
    assert list(loaded) == ["sift_dark"]
    query = truth.iloc[7]
    rows = localize_query(
        Query(query["frame_id"], "night_input", None, (0.0, 0.0, 0.0), path=f"{root}/{query['path']}"),
        loaded,
        retrievals=["global"],
        k=3,
    )
    assert rows[0]["status"] == "localized", rows[0]
    mapped = loaded["sift_dark"].frames.set_index("frame_id").loc[query["frame_id"], ["x", "y", "z"]]
    assert np.linalg.norm(np.array([rows[0][c] for c in "xyz"]) - mapped.to_numpy(float)) < 0.1


def test_some_poses_align_the_map_to_them_and_none_leave_it_scale_free(unposed_drive, sfm_params):
    _, frame_index, truth, cameras = unposed_drive
    params = {**sfm_params, "sfm": {**sfm_params["sfm"], "mapper": {"min_model_size": 3}}}
    # every fourth frame with its true pose: the map is carried onto them by least squares
    some = frame_index.copy()
    some.loc[some.index[::4], POSE] = truth.iloc[::4][POSE].to_numpy()
    plan = _plan(some, map_from_images=True)
    assert plan["mapping"]["how"] == "SfM from images (aligned to the camera poses of 5 of 20 frames)"
    maps, report = build_day_maps(some, cameras, plan, params)
    assert report["positions"] == "poses" and report["aligned_to"] == 5
    frames = maps["sift_dark"].frames.set_index("frame_id")
    true = truth.set_index("frame_id").loc[frames.index, ["x", "y", "z"]].to_numpy(float)
    errors = np.linalg.norm(frames[["x", "y", "z"]].to_numpy(float) - true, axis=1)
    # a few centimetres on the posed frames and on every frame
    assert report["aligned_median_error_m"] < 0.2 and np.median(errors) < 0.2
    # the pairs matched, by frame_id as the map's model names its images (not by path)
    pairs = read_pairs(maps.path / "sift_dark" / "pairs.txt")
    assert len(pairs) == report["pairs"] and {n for p in pairs for n in p} == set(some["frame_id"])

    # no pose and no valid fix: scale-free
    bare = frame_index.iloc[:8].assign(gps_valid=False)
    plan = _plan(bare, map_from_images=True)
    assert plan["mapping"]["how"] == "SfM from images (scale-free: no camera pose or GPS fix on 'day_1')"
    maps, report = build_day_maps(bare, cameras, plan, params)
    assert report["positions"] == "none" and "aligned_median_error_m" not in report
    info = json.loads((maps.path / "sift_dark" / "map.json").read_text())
    assert info["scale_free"] is True and report["registered_frames"] == 8


def test_too_few_registered_frames_leave_mapping_out_saying_so(unposed_drive, sfm_params):
    _, frame_index, _, cameras = unposed_drive
    apart = frame_index.iloc[[0, -1]]  # two frames 19 m apart along the drive: no pair verifies
    plan = _plan(apart, map_from_images=True)
    params = {**sfm_params, "sfm": {**sfm_params["sfm"], "min_registered": 2}}
    with pytest.raises(
        StageSkipped, match=r"SfM from the images of 'day_1' failed: .*0 of 2 images registered"
    ):
        build_day_maps(apart, cameras, plan, params)


def test_a_posed_traversal_is_still_triangulated(unposed_drive):
    _, _, truth, _ = unposed_drive
    plan = _plan(truth, map_from_images=True)
    assert plan["mapping"]["method"] == "triangulation" and plan["mapping"]["runs"] is True
