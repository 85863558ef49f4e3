"""Every combination of labels (on training, validation and test frames), detector checkpoints
and camera poses through ``plan_stages``, against the README's rules written out here by hand:

- segmentation runs with a label on a *training* frame, or a COCO checkpoint for *every* model;
- its metrics run with a label on a *test* frame;
- pose regression runs with one frame whose seven pose values are all finite;
- the map runs when a frame of the map traversal has such a pose.
"""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from night_pipeline.stages import GATES, StageSkipped, left_out, plan_stages, require

FRAMES = ["d_train", "d_val", "d_test", "n_train", "n_test"]
SPLIT = pd.DataFrame({"frame_id": FRAMES, "split": ["train", "val", "test", "train", "test"]})
TRAVERSAL = ["day", "day", "day", "night", "night"]
LABEL_SETS = [
    frozenset(s) for n in range(4) for s in itertools.combinations(["d_train", "d_val", "n_test"], n)
]
READY = {"model": {"pretrained_label_set": "coco", "pretrained_weights": "/models/coco.pth"}}
TRAINED = {"model": {"pretrained_label_set": "coco", "pretrained_weights": None}}
CHECKPOINTS = {
    "absent": None,
    "none_named": {},
    "every_model_ready": {"a": READY, "b": READY},
    "one_model_trains": {"a": READY, "b": TRAINED},
}
POSES = ["none", "map_only", "night_only", "all", "map_missing_qz"]


def _frames(poses: str) -> pd.DataFrame:
    day = np.array([t == "day" for t in TRAVERSAL])
    posed = {"none": ~day & day, "map_only": day, "night_only": ~day, "all": day | ~day,
             "map_missing_qz": day | ~day}[poses]
    frames = pd.DataFrame({"frame_id": FRAMES, "traversal": TRAVERSAL,
                           "condition": np.where(day, "day", "night")})
    for col, value in zip(["x", "y", "z", "qw", "qx", "qy", "qz"], [1.0, 2.0, 0.0, 1.0, 0.0, 0.0, 0.0],
                          strict=True):
        frames[col] = np.where(posed, value, np.nan)
    if poses == "map_missing_qz":
        frames.loc[day, "qz"] = np.nan  # six of seven values: not a pose
    return frames


def _labels(frame_ids) -> dict:
    # an image without annotations and an annotation of an unknown image count for nothing
    images = [{"id": i, "frame_id": f} for i, f in enumerate(sorted(frame_ids))] + [
        {"id": 99, "frame_id": "d_test"}
    ]
    annotations = [{"id": i, "image_id": i} for i in range(len(frame_ids))] + [{"id": 98, "image_id": 1234}]
    return {"images": images, "annotations": annotations}


@pytest.mark.parametrize("poses", POSES)
@pytest.mark.parametrize("checkpoints", list(CHECKPOINTS))
@pytest.mark.parametrize("labelled", LABEL_SETS, ids=lambda s: "+".join(sorted(s)) or "unlabelled")
def test_every_combination_of_labels_checkpoints_and_poses(labelled, checkpoints, poses):
    plan = plan_stages(_frames(poses), _labels(labelled), SPLIT, map_traversal="day",
                       segmentation_models=CHECKPOINTS[checkpoints])
    expected = {
        "segmentation": "d_train" in labelled or checkpoints == "every_model_ready",
        "segmentation_metrics": "n_test" in labelled,
        "pose_regression": poses != "none",
        "mapping": poses in {"map_only", "all"},
    }
    assert {gate: plan[gate]["runs"] for gate in GATES} == expected
    assert set(left_out(plan)) == {gate for gate, runs in expected.items() if not runs}
    for gate, runs in expected.items():
        assert plan[gate]["needs"] == GATES[gate]
        if runs:
            assert plan[gate]["reason"] is None
            require(plan, gate)
        else:
            with pytest.raises(StageSkipped, match=f"^{gate} left out: "):
                require(plan, gate)


@pytest.mark.parametrize(
    ("poses", "reason"),
    [
        ("none", "no frame has a camera pose (0 of 5)"),
        ("night_only", "no frame of the map traversal 'day' has a camera pose (0 of 3)"),
        ("map_missing_qz", "no frame of the map traversal 'day' has a camera pose (0 of 3)"),
    ],
)
def test_the_map_gate_counts_the_frames_it_looked_at(poses, reason):
    plan = plan_stages(_frames(poses), _labels([]), SPLIT, map_traversal="day")
    assert plan["mapping"]["reason"].startswith(reason + "; add camera poses")


def test_the_label_gates_count_the_labelled_frames():
    plan = plan_stages(_frames("all"), _labels(["d_val"]), SPLIT, map_traversal="day")
    assert plan["segmentation"]["reason"].startswith(
        "no instance label on a training frame (1 labelled frames in all)")
    assert plan["segmentation_metrics"]["reason"].startswith(
        "no instance label on a test frame (1 labelled frames in all)")
