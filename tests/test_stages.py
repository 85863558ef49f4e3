"""``plan_stages``: which stages a drive's labels and poses can feed, with the reason for each not."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from night_pipeline.stages import GATES, StageSkipped, left_out, plan_stages, require

FRAMES = pd.DataFrame(
    {
        "frame_id": ["d1", "d2", "n1", "n2"],
        "traversal": ["day", "day", "night", "night"],
        "x": [0.0, 1.0, 0.0, 1.0],
        "y": 0.0,
        "z": 0.0,
        "qw": 1.0,
        "qx": 0.0,
        "qy": 0.0,
        "qz": 0.0,
    }
)
SPLIT = pd.DataFrame({"frame_id": ["d1", "d2", "n1", "n2"], "split": ["train", "test", "train", "test"]})


def _labels(*frame_ids: str) -> dict:
    images = [{"id": i, "frame_id": f} for i, f in enumerate(frame_ids)]
    return {"images": images, "annotations": [{"id": i, "image_id": i} for i in range(len(frame_ids))]}


def test_a_labelled_posed_drive_runs_every_gate():
    plan = plan_stages(FRAMES, _labels("d1", "n2"), SPLIT, map_traversal="day")
    assert set(plan) == set(GATES) and left_out(plan) == {}
    require(plan, "segmentation")  # does not raise


def test_labels_only_on_test_frames_train_nothing_and_say_so():
    plan = plan_stages(FRAMES, _labels("d2", "n2"), SPLIT, map_traversal="day")
    assert set(left_out(plan)) == {"segmentation"}
    assert (
        "no instance label on a training frame (2 labelled frames in all)" in plan["segmentation"]["reason"]
    )
    assert "annotation.sources: coco | labelme | cvat" in plan["segmentation"]["reason"]


def test_no_labels_and_no_poses_leave_out_four_gates_each_saying_what_to_add():
    bare = FRAMES.assign(x=np.nan)
    plan = plan_stages(bare, {"images": [], "annotations": []}, SPLIT, map_traversal="day")
    assert set(left_out(plan)) == {"segmentation", "segmentation_metrics", "pose_regression", "mapping"}
    assert plan["pose_regression"]["reason"] == (
        "no frame has a camera pose (0 of 4); add camera poses in metadata.csv (x, y, z, qw, qx, qy, qz)"
    )
    with pytest.raises(StageSkipped, match="pose_regression left out: no frame has a camera pose"):
        require(plan, "pose_regression")


def test_poses_missing_on_the_map_traversal_only_leave_out_the_map():
    night_posed = FRAMES.assign(x=[np.nan, np.nan, 0.0, 1.0])
    plan = plan_stages(night_posed, _labels("d1", "d2"), SPLIT, map_traversal="day")
    assert set(left_out(plan)) == {"mapping"}
    assert "no frame of the map traversal 'day' has a camera pose (0 of 2)" in plan["mapping"]["reason"]


def test_a_misnamed_map_traversal_is_not_left_out_but_fails_in_mapping():
    plan = plan_stages(FRAMES, _labels("d1", "d2"), SPLIT, map_traversal="day_9")
    assert plan["mapping"]["runs"]


def test_require_names_an_unknown_gate():
    with pytest.raises(KeyError, match="no gate 'patches'"):
        require(plan_stages(FRAMES, _labels("d1"), SPLIT, map_traversal="day"), "patches")


def test_map_from_images_runs_the_map_of_an_unposed_traversal_and_says_how():
    night_posed = FRAMES.assign(x=[np.nan, np.nan, 0.0, 1.0])
    plan = plan_stages(night_posed, _labels("d1", "d2"), SPLIT, map_traversal="day", map_from_images=True)
    assert left_out(plan) == {}
    assert plan["mapping"]["method"] == "sfm_from_images"
    assert plan["mapping"]["how"] == "SfM from images (scale-free: no camera pose or GPS fix on 'day')"
    with_gps = night_posed.assign(gps_valid=True, traversal=["day", "day", "day", "night"])
    plan = plan_stages(with_gps, _labels("d1"), SPLIT, map_traversal="day", map_from_images=True)
    # d1, d2 without a pose, n1 (now a day frame) with one: fewer than 3 poses, 3 GPS fixes
    assert plan["mapping"]["how"] == "SfM from images (aligned to the GPS fixes of 3 of 3 frames)"
    posed = plan_stages(FRAMES, _labels("d1"), SPLIT, map_traversal="day", map_from_images=True)
    assert posed["mapping"]["method"] == "triangulation"  # every map frame posed: known poses
