"""A label file listed in ``annotation.sources`` is named by a parameter, not by the catalog: adding
an annotation to it said "Nothing to run: every output is up to date" and left
``annotations.json`` as it was. ``import_annotations`` declares its sources' patterns as read: an
edited file, or a new one matching a pattern, re-runs the import (and what reads
``annotations``), not ingestion nor the split."""

from __future__ import annotations

import json

import pytest
from tests.bad_input.stale_project import StaleProject, bump_mtime

from night_pipeline.pipelines.annotation.pipeline import create_pipeline as annotation
from night_pipeline.pipelines.ingestion.pipeline import create_pipeline as ingestion


def _pipeline():
    """Ingestion and the annotation nodes that read only its outputs (the label import, the split)."""
    return ingestion() + annotation().only_nodes("import_annotations", "split_frames_by_place")


def _coco(boxes: dict[str, list[list[int]]]) -> str:
    """A COCO file with one image per frame name and a traffic sign per box."""
    images, annotations = [], []
    for image_id, name in enumerate(sorted(boxes), start=1):
        images.append({"id": image_id, "file_name": name, "width": 32, "height": 24})
        for box in boxes[name]:
            annotations.append(
                {"id": len(annotations) + 1, "image_id": image_id, "category_id": 1, "bbox": box}
            )
    return json.dumps(
        {"images": images, "annotations": annotations, "categories": [{"id": 1, "name": "traffic_sign"}]}
    )


@pytest.fixture
def project(tmp_path):
    p = StaleProject(tmp_path)
    (p.raw / "labels").mkdir()
    (p.raw / "labels" / "day.json").write_text(_coco({"t0/cam0/t0_001.png": [[2, 2, 6, 6]]}))
    p.overrides["ingestion"] = {"workers": 1}
    p.overrides["annotation"] = {"sources": [{"format": "coco", "path": "labels/*.json"}]}
    return p


def _annotations(p) -> list[tuple[str, list]]:
    data = json.loads((p.data / "03_primary" / "annotations.json").read_text())
    names = {i["id"]: i["file_name"] for i in data["images"]}
    return sorted((names[a["image_id"]], a["bbox"]) for a in data["annotations"])


def test_an_annotation_added_to_a_listed_label_file_reruns_the_import_only(project):
    p = project
    p.run(_pipeline())
    assert len(_annotations(p)) == 1
    labels = p.raw / "labels" / "day.json"
    labels.write_text(_coco({"t0/cam0/t0_001.png": [[2, 2, 6, 6]], "t0/cam0/t0_003.png": [[10, 4, 5, 5]]}))
    bump_mtime(labels)
    runner = p.run(_pipeline())
    assert p.ran == ["import_annotations"]  # not ingestion, not the split
    assert runner.last_plan.reasons["import_annotations"] == (
        f"the files matching '{p.raw / 'labels' / '*.json'}', which it read, changed"
    )
    assert _annotations(p) == [("t0/cam0/t0_001.png", [2, 2, 6, 6]), ("t0/cam0/t0_003.png", [10, 4, 5, 5])]
    assert p.run(_pipeline()).last_plan.run == []


def test_a_new_file_matching_a_listed_pattern_is_read(project):
    p = project
    p.run(_pipeline())
    (p.raw / "labels" / "night.json").write_text(_coco({"t1/cam0/t1_002.png": [[3, 3, 4, 4]]}))
    p.run(_pipeline())
    assert p.ran == ["import_annotations"]
    assert _annotations(p) == [("t0/cam0/t0_001.png", [2, 2, 6, 6]), ("t1/cam0/t1_002.png", [3, 3, 4, 4])]
