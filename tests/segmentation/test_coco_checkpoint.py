"""A user's local COCO Mask R-CNN checkpoint, used as it is: loaded strictly, its labels read as the
project's classes, no labels needed. No weights are downloaded: the checkpoint here is a
randomly initialised torchvision model of the COCO architecture, saved as a user's would be."""

from __future__ import annotations

import pandas as pd
import pytest
import torch
from torchvision.models.detection import maskrcnn_resnet50_fpn

from night_pipeline.datasets.torch_model_dataset import TorchModelDataset
from night_pipeline.pipelines.segmentation.nodes import train_segmentation_model
from night_pipeline.segmentation.inference import class_labels, prediction_rows
from night_pipeline.segmentation.model import build_coco_maskrcnn, build_maskrcnn
from night_pipeline.segmentation.records import FrameRecord
from night_pipeline.stages import left_out, plan_stages

CLASSES = ["traffic_sign", "street_lamp", "car", "person", "bicycle"]


@pytest.fixture(scope="module")
def coco_checkpoint(tmp_path_factory):
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("coco") / "maskrcnn_resnet50_fpn_coco.pth"
    torch.save(maskrcnn_resnet50_fpn(weights=None, weights_backbone=None, num_classes=91).state_dict(), path)
    return path


def _prediction(labels):
    n = len(labels)
    return {
        "boxes": torch.tensor([[float(i), 0.0, i + 4.0, 4.0] for i in range(n)]),
        "scores": torch.full((n,), 0.9),
        "labels": torch.tensor(labels),
        "masks": torch.ones((n, 8, 8), dtype=torch.bool),
    }


def test_the_checkpoint_loads_strictly_and_its_labels_read_as_the_project_classes(coco_checkpoint):
    model = build_coco_maskrcnn(CLASSES, str(coco_checkpoint))
    saved = torch.load(coco_checkpoint, weights_only=True)
    key = "roi_heads.box_predictor.cls_score.weight"
    assert torch.equal(model.state_dict()[key], saved[key])  # the COCO head is kept, not re-initialised
    names = model.night_pipeline_label_names
    assert (names[0], names[1], names[2], names[12]) == ("person", "bicycle", "car", "traffic_sign")
    assert "street_lamp" not in names and sum(n is not None for n in names) == 4
    # COCO labels 1 person, 3 car, 13 stop sign, 10 traffic light (not a project class)
    record = FrameRecord("f0", "f0.png", "night")
    rows = prediction_rows(record, _prediction([1, 3, 13, 10]), names, "detector")
    assert [r["class"] for r in rows] == ["person", "car", "traffic_sign"]
    assert [r["x0"] for r in rows] == [0.0, 1.0, 2.0]
    _, renumbered = class_labels(record, _prediction([1, 3, 13, 10]), names, CLASSES)
    assert renumbered["labels"].tolist() == [4, 3, 1] and renumbered["boxes"][:, 0].tolist() == [
        0.0,
        1.0,
        2.0,
    ]


def test_a_checkpoint_of_another_architecture_is_named_in_the_error(tmp_path):
    own = tmp_path / "own.pth"
    torch.save(build_maskrcnn(CLASSES, backbone="resnet18", fpn_channels=32).state_dict(), own)
    with pytest.raises(
        ValueError, match=r"own\.pth' is not a COCO checkpoint of torchvision's maskrcnn_resnet50_fpn"
    ):
        build_coco_maskrcnn(CLASSES, str(own))


def test_without_labels_the_plan_runs_segmentation_on_the_checkpoint_for_inference(coco_checkpoint, tmp_path):
    frames = pd.DataFrame({"frame_id": ["n1", "d1"], "traversal": ["night", "day"]})
    split = pd.DataFrame({"frame_id": ["n1", "d1"], "split": ["test", "train"]})
    models = {
        "detector": {
            "name": "detector",
            "classes": CLASSES,
            "model": {"pretrained_weights": str(coco_checkpoint), "pretrained_label_set": "coco"},
        }
    }
    no_labels = {"images": [], "annotations": []}
    plan = plan_stages(frames, no_labels, split, map_traversal="day", segmentation_models=models)
    assert plan["segmentation"]["runs"] and "segmentation_metrics" in left_out(plan)
    without = plan_stages(
        frames,
        no_labels,
        split,
        map_traversal="day",
        segmentation_models={"detector": {"model": {"pretrained_label_set": "coco"}}},
    )
    assert "or a local COCO Mask R-CNN checkpoint" in without["segmentation"]["reason"]
    params = {
        **models["detector"],
        "model": {**models["detector"]["model"], "box_score_thresh": 0.3},
        "train": {"epochs": 4},
    }
    model = train_segmentation_model(frames, no_labels, split, plan, {"raw_root": str(tmp_path)}, params)
    assert not model.training and model.roi_heads.score_thresh == 0.3
    # the model artefact rebuilds the COCO architecture with its label names
    dataset = TorchModelDataset(filepath=str(tmp_path / "model.pt"))
    dataset.save(model)
    again = dataset.load()
    assert again.night_pipeline_label_names == model.night_pipeline_label_names
    key = "roi_heads.mask_predictor.mask_fcn_logits.weight"
    assert torch.equal(again.state_dict()[key], model.state_dict()[key])
