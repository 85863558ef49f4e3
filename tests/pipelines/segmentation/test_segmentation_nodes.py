"""Nodes of the segmentation pipeline on tiny frames: train, evaluate, infer, the instance source switch."""

from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
import torch
import yaml
from tests.support import stage_plan_running_all

from night_pipeline.annotation.masks import encode_rle
from night_pipeline.pipelines.segmentation import create_pipeline
from night_pipeline.pipelines.segmentation.nodes import (
    collect_segmentation_metrics,
    evaluate_segmentation_model,
    predict_instances,
    select_instances,
    train_segmentation_model,
)
from night_pipeline.segmentation.records import INSTANCE_COLUMNS

PLAN = stage_plan_running_all()

PROJECT = Path(__file__).resolve().parents[3]


@pytest.fixture
def drive(tmp_path):
    """Eight 64x64 frames with a bright square (traffic_sign) each, COCO labels and a split."""
    rng = np.random.default_rng(0)
    rows, images, anns = [], [], []
    for i in range(8):
        rel = f"t/cam0/f{i}.png"
        (tmp_path / "t" / "cam0").mkdir(parents=True, exist_ok=True)
        image = (rng.random((64, 64)) * 40).astype(np.uint8)
        mask = np.zeros((64, 64), np.uint8)
        x, y = rng.integers(4, 44, 2)
        mask[y : y + 14, x : x + 14] = 1
        image[mask > 0] = 220
        cv2.imwrite(str(tmp_path / rel), image)
        rows.append(
            {
                "frame_id": f"f{i}",
                "path": rel,
                "condition": "night" if i % 2 else "day",
                "width": 64,
                "height": 64,
            }
        )
        images.append({"id": i + 1, "frame_id": f"f{i}", "file_name": rel, "width": 64, "height": 64})
        anns.append(
            {
                "id": i + 1,
                "image_id": i + 1,
                "category_id": 1,
                "segmentation": encode_rle(mask),
                "bbox": [int(x), int(y), 14, 14],
                "area": 196,
                "object_id": f"traffic_sign_{i}",
            }
        )
    annotations = {
        "images": images,
        "annotations": anns,
        "categories": [{"id": 1, "name": "traffic_sign", "supercategory": "static"}],
    }
    split = pd.DataFrame(
        {
            "frame_id": [f"f{i}" for i in range(8)],
            "split": ["train"] * 5 + ["test"] * 3,
            "place_id": ["p0"] * 5 + ["p1"] * 3,
        }
    )
    shared = {
        "raw_root": str(tmp_path),
        "source": "predicted",
        "device": "cpu",
        "checkpoint_dir": str(tmp_path / "ckpt"),
        "resume": True,
        "progress": False,
    }
    params = {
        "name": "detector",
        "classes": ["traffic_sign"],
        "score_threshold": 0.0,
        "eval_batch_size": 4,
        "model": {
            "backbone": "resnet18",
            "norm": "group",
            "fpn_channels": 16,
            "representation_size": 32,
            "mask_head_layers": 1,
            "mask_head_channels": 16,
            "min_size": 64,
            "max_size": 64,
            "anchor_sizes": [8, 16, 32, 64, 128],
            "rpn_post_nms_top_n_train": 64,
            "box_batch_size_per_image": 32,
            "rpn_pre_nms_top_n_test": 50,
            "rpn_post_nms_top_n_test": 20,
            "box_detections_per_img": 5,
            "box_score_thresh": 0.0,
        },
        "train": {
            "epochs": 1,
            "steps_per_epoch": 2,
            "batch_size": 2,
            "lr": 1e-3,
            "warmup_steps": 1,
            "crop": None,
            "seed": 0,
        },
    }
    return pd.DataFrame(rows), annotations, split, shared, params


def test_train_evaluate_predict(drive):
    frames, annotations, split, shared, params = drive
    model = train_segmentation_model(frames, annotations, split, PLAN, shared, params)
    assert (Path(shared["checkpoint_dir"]) / "detector" / "last.pt").exists()
    assert model.night_pipeline_metadata["train_frames"] == 5
    metrics = evaluate_segmentation_model(model, frames, annotations, split, PLAN, shared, params)
    assert metrics["train_iterations"] == 2 and metrics["overall"]["frames"] == 3
    assert set(metrics["per_condition"]) == {"day", "night"}
    assert 0.0 <= metrics["overall"]["segm"]["per_class"]["traffic_sign"]["map_50"] <= 1.0
    table = predict_instances(model, frames, shared, params)
    assert list(table.columns) == INSTANCE_COLUMNS and len(table) > 0
    assert set(table["source"]) == {"predicted"} and set(table["model"]) == {"detector"}
    # the rows are this model's detections: the same frame through the model gives the same boxes and scores
    image = torch.from_numpy(cv2.imread(str(Path(shared["raw_root"]) / frames.path[0]), 0)).float() / 255
    with torch.no_grad():
        direct = model([image[None].repeat(3, 1, 1)])[0]
    rows = table[table["frame_id"] == "f0"]
    assert np.allclose(rows["score"].to_numpy(), direct["scores"].numpy(), atol=1e-5)
    assert np.allclose(rows[["x0", "y0", "x1", "y1"]].to_numpy(), direct["boxes"].numpy(), atol=1e-3)
    # and another model gives other instances
    with torch.no_grad():
        model.roi_heads.box_predictor.cls_score.bias.add_(torch.tensor([0.0, 3.0]))
    assert not np.allclose(
        predict_instances(model, frames, shared, params)["score"].to_numpy()[: len(rows)],
        rows["score"].to_numpy(),
    )
    cut = predict_instances(model, frames, shared, {**params, "score_threshold": 0.5})
    assert (cut["score"] >= 0.5).all() and model.roi_heads.score_thresh == 0.0
    # test-time settings act on the trained model for the step only: the kept detections per frame are
    # the best of the model's own, and one proposal after the RPN's NMS leaves at most one detection
    full = predict_instances(model, frames, shared, params)
    assert full.groupby("frame_id").size().max() == 5
    top = predict_instances(model, frames, shared, {**params, "inference": {"detections_per_img": 2}})
    assert (top.groupby("frame_id").size() <= 2).all() and set(top["frame_id"]) == set(full["frame_id"])
    best = full.sort_values("score", ascending=False).groupby("frame_id").head(2)
    assert np.allclose(sorted(top["score"]), sorted(best["score"]), atol=1e-5)
    one = predict_instances(model, frames, shared, {**params, "inference": {"rpn_post_nms_top_n": 1}})
    assert (one.groupby("frame_id").size() <= 1).all()
    assert model.roi_heads.detections_per_img == 5 and model.rpn._post_nms_top_n["testing"] == 20
    fewer = evaluate_segmentation_model(
        model, frames, annotations, split, PLAN, shared, {**params, "inference": {"detections_per_img": 1}}
    )
    assert fewer["overall"]["predictions"] <= 3 < metrics["overall"]["predictions"]
    with pytest.raises(ValueError, match=r"segmentation\.models\.detector\.inference.*rpn_post_nms"):
        predict_instances(model, frames, shared, {**params, "inference": {"rpn_post_nms": 100}})
    with pytest.raises(ValueError, match=r"inference\.detections_per_img must be an integer >= 1"):
        predict_instances(model, frames, shared, {**params, "inference": {"detections_per_img": 0}})
    selected = select_instances(annotations, shared, table)
    assert selected.equals(table[INSTANCE_COLUMNS])


def test_ground_truth_source(drive):
    frames, annotations, split, shared, params = drive
    shared = {**shared, "source": "ground_truth"}
    empty = predict_instances(torch.nn.Module(), frames, shared, params)
    assert empty.empty and list(empty.columns) == INSTANCE_COLUMNS
    table = select_instances(annotations, shared, empty)
    assert len(table) == 8 and set(table["source"]) == {"ground_truth"} and (table["score"] == 1.0).all()
    assert table.iloc[0][["x0", "y0"]].tolist() == annotations["annotations"][0]["bbox"][:2]
    with pytest.raises(ValueError, match="source must be one of"):
        select_instances(annotations, {"source": "oracle"}, empty)
    metrics = collect_segmentation_metrics(shared, {"model": "a"}, {"model": "b"})
    assert metrics["instances_source"] == "ground_truth" and set(metrics["models"]) == {"a", "b"}


def test_namespaced_instances_and_paper_config():
    one = create_pipeline()
    assert {"detector.segmentation_model", "instances", "segmentation_metrics"} <= one.all_outputs()
    assert "params:segmentation.models.detector" in one.inputs()
    two = create_pipeline(namespaces=("semantic", "dynamic"))
    assert {"semantic.segmentation_model", "dynamic.segmentation_model", "instances"} <= two.all_outputs()
    assert {"params:segmentation.models.semantic", "params:segmentation.models.dynamic"} <= two.inputs()
    paper = yaml.safe_load((PROJECT / "conf" / "paper" / "parameters_segmentation.yml").read_text())
    models = paper["segmentation"]["models"]
    assert models["semantic"]["classes"] == ["traffic_sign", "street_lamp"]
    assert models["semantic"]["model"]["backbone"] == "resnet101"
    assert len(models["dynamic"]["classes"]) == 90 and models["dynamic"]["model"]["pretrained_weights"]


def test_same_config_same_model(drive, tmp_path):
    frames, annotations, split, shared, params = drive
    runs = [{**shared, "checkpoint_dir": str(tmp_path / d)} for d in ("a", "b")]
    a, b = (train_segmentation_model(frames, annotations, split, PLAN, run, params) for run in runs)
    for key, value in a.state_dict().items():
        assert torch.equal(b.state_dict()[key], value), key


def test_eval_every_keeps_every_nth_test_frame_of_each_condition():
    from night_pipeline.segmentation.steps import _every_nth

    frames = pd.DataFrame({"frame_id": [f"d{i:02d}" for i in range(9)] + [f"n{i:02d}" for i in range(5)],
                           "condition": ["day"] * 9 + ["night"] * 5})
    test = set(frames["frame_id"]) - {"d01"}
    kept = _every_nth(frames, test, {"day": 4, "night": 1})
    assert kept == {"d00", "d05"} | {f"n{i:02d}" for i in range(5)}
    assert _every_nth(frames, test, None) == test
    with pytest.raises(ValueError, match=r"eval_every.day must be an integer >= 1, got 0"):
        _every_nth(frames, test, {"day": 0})
