"""Frames under a folder symlinked outside raw_root (``allow_outside_root: true``) are not among
``raw_frames`` (the catalog's image files: folder symlinks are not followed), so the runner did
not see them change: an edited frame there left ``frame_index`` as it was ("Nothing to run").
``list_frames`` declares them as read: an edit, a deletion re-run ingestion, and nothing else."""

from __future__ import annotations

import json

import cv2
import pandas as pd
import pytest
from kedro.pipeline import Node, Pipeline
from kedro_datasets.json import JSONDataset
from tests.bad_input.stale_project import StaleProject, bump_mtime
from tests.support import frame_image

from night_pipeline.pipelines.ingestion.pipeline import create_pipeline as ingestion

INGESTION = ["list_frames", "inspect_frames", "build_frame_index"]


def count_traversals(traversals: pd.DataFrame) -> dict:
    return {"traversals": len(traversals)}


PIPELINE = ingestion() + Pipeline(
    [Node(count_traversals, "raw_traversals", "traversal_count", name="count_traversals")]
)


@pytest.fixture
def project(tmp_path):
    p = StaleProject(tmp_path)
    elsewhere = tmp_path / "elsewhere" / "t1_cam0"  # t1's camera folder lives on another disk
    elsewhere.parent.mkdir()
    (p.raw / "t1" / "cam0").rename(elsewhere)
    (p.raw / "t1" / "cam0").symlink_to(elsewhere, target_is_directory=True)
    p.overrides["ingestion"] = {"allow_outside_root": True, "workers": 1, "max_bad_fraction": 0.5}
    p.elsewhere = elsewhere
    return p


def _catalog(p):
    catalog = p.catalog(PIPELINE)
    catalog["traversal_count"] = JSONDataset(filepath=str(p.data / "traversal_count.json"))
    return catalog


def _index(p) -> pd.DataFrame:
    return pd.read_parquet(p.data / "02_intermediate" / "frame_index.parquet").set_index("frame_id")


def test_a_frame_edited_under_a_folder_symlinked_outside_raw_root_reruns_ingestion(project):
    p = project
    p.run(PIPELINE, _catalog(p))
    before = _index(p)
    assert len(before) == 12 and before.loc["t1_002", "path"] == "t1/cam0/t1_002.png"  # admitted
    frame = p.elsewhere / "t1_002.png"
    cv2.imwrite(str(frame), frame_image(90))  # same size, other pixels
    bump_mtime(frame)
    runner = p.run(PIPELINE, _catalog(p))
    assert p.ran == INGESTION  # count_traversals reads nothing that changed
    # named as the metadata names it: through the link
    assert (
        runner.last_plan.reasons["list_frames"]
        == f"file '{p.raw / 't1/cam0/t1_002.png'}', which it read, changed"
    )
    after = _index(p)
    assert after.loc["t1_002", "content_hash"] != before.loc["t1_002", "content_hash"]
    assert after.drop(index="t1_002").equals(before.drop(index="t1_002"))
    assert p.run(PIPELINE, _catalog(p)).last_plan.run == []


def test_a_frame_deleted_there_is_seen_missing(project):
    p = project
    p.run(PIPELINE, _catalog(p))
    (p.elsewhere / "t1_004.png").unlink()
    runner = p.run(PIPELINE, _catalog(p))
    assert p.ran == INGESTION
    assert runner.last_plan.reasons["list_frames"].endswith("t1_004.png', which it read, is missing")
    assert "t1_004" not in _index(p).index
    report = json.loads((p.data / "08_reporting" / "ingestion_report.json").read_text())
    assert [r["frame_id"] for r in report["rejected_frames"]] == ["t1_004"]
