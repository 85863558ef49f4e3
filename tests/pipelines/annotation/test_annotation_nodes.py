"""Nodes of the annotation pipeline on small inputs."""

import json

import numpy as np
import pandas as pd
import pytest

from night_pipeline.annotation.classmap import UnknownClassError
from night_pipeline.annotation.masks import encode_rle
from night_pipeline.pipelines.annotation import create_pipeline
from night_pipeline.pipelines.annotation.nodes import (
    import_annotations,
    report_annotations,
    split_frames,
    transfer_day_labels,
)


def _frame_index():
    rows = []
    for t, cond in (("day_1", "day"), ("night_1", "night")):
        for i in range(10):
            rows.append(
                {
                    "frame_id": f"{t}_{i:05d}",
                    "traversal": t,
                    "condition": cond,
                    "camera": "cam0",
                    "path": f"{t}/cam0/{t}_{i:05d}.png",
                    "width": 32,
                    "height": 24,
                    "seq": i,
                    "x": float(i * 2),
                    "y": 0.0,
                    "latitude": np.nan,
                    "longitude": np.nan,
                    "gps_valid": False,
                }
            )
    return pd.DataFrame(rows)


def _raw(t):
    mask = np.zeros((24, 32), np.uint8)
    mask[4:8, 4:8] = 1
    return {
        "images": [
            {
                "id": 1,
                "file_name": f"{t}/cam0/{t}_00000.png",
                "frame_id": f"{t}_00000",
                "width": 32,
                "height": 24,
            }
        ],
        "annotations": [
            {
                "id": 1,
                "image_id": 1,
                "category_id": 1,
                "segmentation": encode_rle(mask),
                "object_id": "traffic_sign_001",
            }
        ],
        "categories": [{"id": 1, "name": "traffic_sign"}],
    }


@pytest.fixture
def params(tmp_path):
    return {
        "raw_root": str(tmp_path),
        "seed": 0,
        "use_raw_annotations": True,
        "sources": [],
        "class_map": {
            "classes": ["traffic_sign", "car"],
            "aliases": {"sign": "traffic_sign"},
            "static": ["traffic_sign"],
            "dynamic": ["car"],
        },
        "split": {"fractions": {"train": 0.5, "val": 0.25, "test": 0.25}, "place_length_m": 5.0},
        "label_transfer": {"statuses": ["verified"]},
    }


def test_import_raw_partitions_and_user_labelme(params, tmp_path):
    (tmp_path / "labels").mkdir()
    (tmp_path / "labels" / "a.json").write_text(
        json.dumps(
            {
                "imagePath": "night_1_00003.png",
                "imageWidth": 32,
                "imageHeight": 24,
                "shapes": [{"label": "Sign", "points": [[1, 1], [6, 1], [6, 6]], "shape_type": "polygon"}],
            }
        )
    )
    params["sources"] = [{"format": "labelme", "path": "labels/*.json"}]
    raw = {"day_1": lambda: _raw("day_1"), "night_1": lambda: _raw("night_1")}
    coco, report = import_annotations(raw, _frame_index(), params)
    assert report["files"] == 3 and report["annotations"] == 3
    assert sorted(im["frame_id"] for im in coco["images"]) == [
        "day_1_00000",
        "night_1_00000",
        "night_1_00003",
    ]
    params["sources"] = [{"format": "labelme", "path": "missing/*.json"}]
    with pytest.raises(FileNotFoundError, match="no file matches"):
        import_annotations(raw, _frame_index(), params)


def test_unknown_class_stops_the_node(params):
    bad = _raw("day_1")
    bad["categories"][0]["name"] = "hydrant"
    with pytest.raises(UnknownClassError, match="hydrant"):
        import_annotations({"day_1": bad}, _frame_index(), params)


def test_split_and_transfer_and_report(params):
    frames = _frame_index()
    split, summary = split_frames(frames, params)
    assert list(split.columns) == ["frame_id", "split", "place_id"] and len(split) == 20
    assert (split.groupby("place_id")["split"].nunique() == 1).all()
    coco, imported = import_annotations({"day_1": _raw("day_1"), "night_1": _raw("night_1")}, frames, params)
    pairs = pd.DataFrame(
        {
            "night_frame_id": ["night_1_00000"],
            "day_frame_id": ["day_1_00000"],
            "gps_distance_m": [0.5],
            "inliers": [40],
            "homography": [list(np.eye(3).ravel())],
            "status": ["verified"],
        }
    )
    transferred, transfer = transfer_day_labels(coco, pairs, params)
    assert transfer["transferred"] == 1 and transfer["agreement"]["mean_mask_iou"] == 1.0
    report = report_annotations(imported, summary, transfer)
    assert set(report) == {"import", "split", "label_transfer"}


def test_pipeline_outputs_the_contract_names():
    outputs = create_pipeline().all_outputs()
    assert {"annotations", "data_split", "annotation_report"} <= outputs
    assert {"frame_index", "raw_annotations", "frame_pairs"} <= create_pipeline().inputs()
