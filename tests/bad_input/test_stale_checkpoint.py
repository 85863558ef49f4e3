"""A COCO checkpoint replaced in place at its ``pretrained_weights`` path is named by a parameter,
not by the catalog: the runner said "Nothing to run" and the instances still came from the old
weights. ``train_segmentation_model`` declares the file as read: replacing it re-runs the model
node and what reads the model, nothing else.

torchvision's ResNet-50 Mask R-CNN (170 MB of weights) is stood in for by a one-tensor module
built from the checkpoint with the project's own reader (``read_state_dict``); the node, the
steps and the parameters are the project's."""

from __future__ import annotations

import json

import pandas as pd
import pytest
import torch
from kedro.framework.hooks import hook_impl
from kedro.framework.hooks.manager import _create_hook_manager
from kedro.io import DataCatalog, MemoryDataset
from kedro.pipeline import Node, Pipeline
from kedro_datasets.json import JSONDataset
from kedro_datasets.pandas import ParquetDataset
from kedro_datasets.pickle import PickleDataset
from tests.bad_input.stale_project import bump_mtime
from tests.support import stage_plan_running_all

from night_pipeline.pipelines.segmentation.nodes import train_segmentation_model
from night_pipeline.runners import IncrementalRunner
from night_pipeline.segmentation import model as segmentation_model


class StandIn(torch.nn.Module):
    """The checkpoint's ``w`` as the model's only weight."""

    def __init__(self, state: dict):
        super().__init__()
        self.w = torch.nn.Parameter(state["w"].clone())


def build_stand_in(class_names, pretrained_weights=None, version="v1", **kwargs):
    return StandIn(segmentation_model.read_state_dict(pretrained_weights))


def describe_model(model) -> dict:
    return {"w": model.w.detach().tolist()}


def count_frames(frame_index: pd.DataFrame) -> dict:
    return {"frames": len(frame_index)}


PIPELINE = Pipeline(
    [
        Node(
            train_segmentation_model,
            ["frame_index", "annotations", "data_split", "stage_plan", "params:segmentation", "params:model"],
            "segmentation_model",
            name="train_segmentation_model",
        ),
        Node(describe_model, "segmentation_model", "model_summary", name="describe_model"),
        Node(count_frames, "frame_index", "frame_count", name="count_frames"),
    ]
)


@pytest.fixture
def project(tmp_path, monkeypatch):
    monkeypatch.setattr(segmentation_model, "build_coco_maskrcnn", build_stand_in)
    weights = tmp_path / "coco.pth"
    torch.save({"w": torch.tensor([1.0, 2.0])}, weights)
    files = {
        "frame_index": ParquetDataset(filepath=str(tmp_path / "frame_index.parquet")),
        "annotations": JSONDataset(filepath=str(tmp_path / "annotations.json")),
        "data_split": ParquetDataset(filepath=str(tmp_path / "data_split.parquet")),
        "stage_plan": JSONDataset(filepath=str(tmp_path / "stage_plan.json")),
    }
    files["frame_index"].save(pd.DataFrame({"frame_id": ["t0_000"], "path": ["t0/cam0/t0_000.png"]}))
    files["annotations"].save({"images": [], "annotations": [], "categories": []})
    files["data_split"].save(pd.DataFrame({"frame_id": ["t0_000"], "split": ["test"]}))
    files["stage_plan"].save(stage_plan_running_all())
    params = {
        "segmentation": {"progress": False},
        "model": {
            "name": "coco",
            "classes": ["person", "car"],
            "model": {"pretrained_weights": str(weights), "pretrained_label_set": "coco"},
        },
    }

    def run() -> tuple[IncrementalRunner, list[str]]:
        catalog = DataCatalog(
            {
                **files,
                "segmentation_model": PickleDataset(filepath=str(tmp_path / "model.pkl")),
                "model_summary": JSONDataset(filepath=str(tmp_path / "model_summary.json")),
                "frame_count": JSONDataset(filepath=str(tmp_path / "frame_count.json")),
            }
        )
        for key, value in params.items():
            catalog[f"params:{key}"] = MemoryDataset(value)
        ran = []

        class Spy:
            @hook_impl
            def before_node_run(self, node):
                ran.append(node.name)

        manager = _create_hook_manager()
        manager.register(Spy())
        runner = IncrementalRunner(
            manifest_path=tmp_path / "manifest.json", packages=("night_pipeline", "tests")
        )
        runner.run(PIPELINE, catalog, hook_manager=manager)
        return runner, ran

    return tmp_path, weights, run


def test_a_checkpoint_replaced_in_place_reruns_the_model_and_its_readers(project):
    root, weights, run = project
    assert sorted(run()[1]) == ["count_frames", "describe_model", "train_segmentation_model"]
    assert json.loads((root / "model_summary.json").read_text()) == {"w": [1.0, 2.0]}
    size = weights.stat().st_size
    torch.save({"w": torch.tensor([3.0, 4.0])}, weights)  # the same path, the same size
    assert weights.stat().st_size == size
    bump_mtime(weights)
    runner, ran = run()
    assert ran == ["train_segmentation_model", "describe_model"]  # count_frames reads no checkpoint
    assert runner.last_plan.reasons["train_segmentation_model"] == f"file '{weights}', which it read, changed"
    assert json.loads((root / "model_summary.json").read_text()) == {"w": [3.0, 4.0]}
    assert run()[1] == []


def test_a_checkpoint_touched_but_unchanged_reruns_nothing(project):
    _, weights, run = project
    run()
    bump_mtime(weights)
    assert run()[1] == []
