"""Node-level tests of the synthetic pipeline, on the test profile's tiny drive."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from pycocotools import mask as mask_utils

from night_pipeline.geometry import quaternion_to_rotation
from night_pipeline.pipelines.synthetic.nodes import (
    build_synthetic_world,
    compute_nearest_day_truth,
    describe_cameras,
    plan_synthetic_traversals,
    render_synthetic_frames,
    validate_synthetic_parameters,
)
from night_pipeline.synthetic.spec import ParameterError


def _run(params: dict):
    spec = validate_synthetic_parameters(params)
    world = build_synthetic_world(spec)
    plan = plan_synthetic_traversals(spec, world)
    traversals, metadata, coco, manifest = render_synthetic_frames(spec, world, plan)
    assert traversals is plan["traversals"]
    return world, traversals, metadata, coco, manifest


@pytest.fixture(scope="module")
def drive(tmp_path_factory, test_parameters):
    params = copy.deepcopy(test_parameters["synthetic"])
    params["raw_root"] = str(tmp_path_factory.mktemp("drive") / "raw")
    return params, *_run(params)


def test_plan_gives_every_traversal_frames_with_poses_and_gps(drive):
    params, world, traversals, metadata, *_ = drive
    assert list(traversals["traversal"]) == [t["name"] for t in params["traversals"]]
    assert set(traversals["condition"]) == {"day", "night"}
    for name, table in metadata.items():
        assert len(table) == traversals.set_index("traversal").loc[name, "frames"] >= 2
        assert table["frame_id"].is_unique
        q = table[["qw", "qx", "qy", "qz"]].to_numpy()
        assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
        steps = np.linalg.norm(np.diff(table[["x", "y"]].to_numpy(), axis=0), axis=1)
        speed, interval = [(t["speed_mps"], t["frame_interval_s"]) for t in params["traversals"]
                           if t["name"] == name][0]
        assert np.median(steps) == pytest.approx(speed * interval, rel=0.15)
        assert pd.to_datetime(table["timestamp"]).is_monotonic_increasing
    # frame positions of two traversals never coincide: offsets and timing differ
    a, b = metadata["day_1"][["x", "y"]].to_numpy(), metadata["day_2"][["x", "y"]].to_numpy()
    nearest = np.min(np.linalg.norm(a[:, None] - b[None], axis=2), axis=1)
    assert np.median(nearest) > 0.05


def test_gps_noise_has_the_configured_size(tmp_path, test_parameters):
    params = copy.deepcopy(test_parameters["synthetic"])
    params["world"]["route_length_m"] = 400.0
    params["gps"]["noise_correlation"] = 0.0
    world = build_synthetic_world(params)
    metadata = plan_synthetic_traversals(params, world)["metadata"]
    from night_pipeline.geometry import geodetic_to_enu

    table = metadata["day_1"]
    east, north = geodetic_to_enu(table["latitude"], table["longitude"], params["gps"]["origin_lat"],
                                  params["gps"]["origin_lon"])
    err = np.concatenate([east - table["x"], north - table["y"]])
    assert np.std(err) == pytest.approx(params["gps"]["noise_m"], rel=0.25)


def test_frames_are_written_in_the_raw_layout(drive):
    params, world, traversals, metadata, coco, manifest = drive
    root = Path(params["raw_root"])
    for table in metadata.values():
        for rel in table["file"]:
            img = cv2.imread(str(root / rel), cv2.IMREAD_UNCHANGED)
            assert img.shape == (params["image"]["height"], params["image"]["width"])
            assert img.dtype == np.uint8
            assert rel in manifest["frames"]
    assert manifest["status"] == "complete"
    assert not list(root.rglob("*.tmp-*")), "no temporary file is left behind"


def test_coco_masks_match_the_objects_in_the_frames(drive):
    params, world, traversals, metadata, coco, manifest = drive
    names = {c["id"]: c["name"] for c in coco["day_1"]["categories"]}
    assert set(names.values()) == set(params["annotation"]["classes"])
    seen = {a["object_id"] for doc in coco.values() for a in doc["annotations"]}
    assert any(o.startswith("traffic_sign_") for o in seen)
    assert any(o.startswith("street_lamp_") for o in seen)
    for doc in coco.values():
        ids = [a["id"] for a in doc["annotations"]]
        assert len(ids) == len(set(ids))
        for ann in doc["annotations"][:50]:
            m = mask_utils.decode({"size": ann["segmentation"]["size"],
                                   "counts": ann["segmentation"]["counts"].encode()})
            assert m.sum() == ann["area"] >= params["annotation"]["min_area_px"]
            ys, xs = np.nonzero(m)
            assert ann["bbox"] == [xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1]
    # a sign keeps its identity across traversals (it is static), a car does not exist in all
    sign_ids = [{a["object_id"] for a in d["annotations"] if a["category_id"] == 1} for d in coco.values()]
    assert set.intersection(*sign_ids)


def test_same_parameters_give_byte_identical_files_whatever_the_workers(drive, tmp_path):
    params, *_, coco, manifest = drive
    other = copy.deepcopy(params)
    other["raw_root"] = str(tmp_path / "again")
    other["workers"] = 2
    *_, coco_again, manifest_again = _run(other)
    assert manifest_again["frames"] == manifest["frames"]
    assert json.dumps(coco_again, sort_keys=True) == json.dumps(coco, sort_keys=True)


def test_a_second_run_overwrites_only_its_own_files_and_prunes_stale_frames(drive, tmp_path):
    params = copy.deepcopy(drive[0])
    params["raw_root"] = str(tmp_path / "raw")
    *_, manifest = _run(params)
    root = Path(params["raw_root"])
    (root / "synthetic_manifest.json").write_text(json.dumps(manifest))
    shorter = copy.deepcopy(params)
    shorter["world"]["route_length_m"] = 30.0
    *_, manifest2 = _run(shorter)
    stale = set(manifest["frames"]) - set(manifest2["frames"])
    assert stale and not any((root / rel).exists() for rel in stale)


def test_the_generator_refuses_a_folder_with_foreign_data(synthetic_params):
    root = Path(synthetic_params["raw_root"])
    (root / "day_1").mkdir(parents=True)
    (root / "day_1" / "my_frame.bmp").write_bytes(b"user data")
    with pytest.raises(ParameterError, match="did not write"):
        validate_synthetic_parameters(synthetic_params)
    (root / "synthetic_manifest.json").write_text(json.dumps({"frames": {}}))
    with pytest.raises(ParameterError, match="my_frame.bmp"):
        validate_synthetic_parameters(synthetic_params)
    assert (root / "day_1" / "my_frame.bmp").read_bytes() == b"user data"


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("image", "width"), -640, "synthetic.image.width must be a positive integer"),
        (("image", "height"), 0, "synthetic.image.height"),
        (("world", "route_length_m"), -5, "synthetic.world.route_length_m"),
        (("traversals", 0, "speed_mps"), 0, r"synthetic.traversals\[0\].speed_mps"),
        (("traversals", 1, "start_offset_m"), 1000.0, "zero frames"),
        (("annotation", "classes"), ["traffic_sign", "unicorn"], "unknown class 'unicorn'"),
        (("dynamic_objects", "tanks"), 1.0, "synthetic.dynamic_objects.tanks is unknown"),
        (("world", "sign_designs"), ["stop", "info"], "at least four designs"),
    ],
)
def test_invalid_parameters_stop_before_any_work(synthetic_params, path, value, message):
    target = synthetic_params
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    with pytest.raises(ParameterError, match=message):
        validate_synthetic_parameters(synthetic_params)
    assert not Path(synthetic_params["raw_root"]).exists()


def test_a_drive_without_night_is_refused(synthetic_params):
    for trav in synthetic_params["traversals"]:
        trav["condition"] = "day"
    with pytest.raises(ParameterError, match="no night traversal"):
        validate_synthetic_parameters(synthetic_params)


def test_an_unwritable_output_folder_is_refused(synthetic_params, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    synthetic_params["raw_root"] = str(blocker / "raw")
    with pytest.raises(ParameterError, match="raw_root .* is not writable"):
        validate_synthetic_parameters(synthetic_params)


def test_nearest_day_truth_finds_the_closest_frame(drive):
    _, world, traversals, metadata, *_ = drive
    truth = compute_nearest_day_truth(traversals, {k: (lambda v=v: v) for k, v in metadata.items()})
    night = metadata["night_1"]
    nights = [m for name, m in metadata.items() if name.startswith("night")]
    assert len(nights) == 2 and len(truth) == 2 * sum(len(m) for m in nights)  # two day drives each
    row = truth.iloc[len(night) // 2]
    day = metadata[row.day_traversal].set_index("frame_id")
    n = night.set_index("frame_id").loc[row.night_frame_id]
    d = np.linalg.norm(day[["x", "y", "z"]].to_numpy() - n[["x", "y", "z"]].to_numpy(float), axis=1)
    assert day.index[np.argmin(d)] == row.day_frame_id
    assert row.distance_m == pytest.approx(d.min())
    r_n = quaternion_to_rotation(n[["qw", "qx", "qy", "qz"]].to_numpy(float))
    assert r_n.shape == (3, 3)
    assert (truth["angle_deg"] < 10).all()


def test_describe_cameras_gives_pinhole_intrinsics(synthetic_params):
    cams = describe_cameras(synthetic_params)
    cam = cams[synthetic_params["camera"]["name"]]
    assert cam["width"] == synthetic_params["image"]["width"]
    assert cam["cx"] == cam["width"] / 2
    # fx follows from the horizontal field of view
    half = np.radians(synthetic_params["image"]["hfov_deg"] / 2)
    assert np.degrees(2 * np.arctan(cam["width"] / 2 / cam["fx"])) == pytest.approx(np.degrees(2 * half))
