"""Files a node reads beside the catalog (named by a parameter or by its data) are fingerprinted
with its record: editing one re-runs the node and what is downstream, as for a catalog input."""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

import pytest
from kedro.io import DataCatalog, MemoryDataset
from kedro.pipeline import Node, Pipeline
from kedro_datasets.json import JSONDataset

from night_pipeline.incremental import reads
from night_pipeline.runners import IncrementalRunner


def read_named_file(params: dict) -> dict:
    """A node reading the file its parameter names (as a checkpoint or a label file is read)."""
    reads.declare(params["weights"])
    return {"weights": Path(params["weights"]).read_text()}


def read_matching_files(params: dict) -> dict:
    reads.declare_glob(params["labels"])
    return {"labels": sorted(Path(p).read_text() for p in Path(params["labels"]).parent.glob("*.json"))}


def downstream(value: dict) -> dict:
    return {"seen": value}


def unrelated(params: dict) -> dict:
    return {"n": len(params)}


PIPELINE = Pipeline(
    [
        Node(read_named_file, "params:model", "model", name="read_named_file"),
        Node(downstream, "model", "report", name="downstream"),
        Node(read_matching_files, "params:annotation", "labels", name="read_matching_files"),
        Node(unrelated, "params:model", "other", name="unrelated"),
    ]
)


@pytest.fixture
def project(tmp_path):
    (tmp_path / "weights.pth").write_text("old weights")
    (tmp_path / "labels").mkdir()
    (tmp_path / "labels" / "a.json").write_text("[1]")
    params = {
        "model": {"weights": str(tmp_path / "weights.pth")},
        "annotation": {"labels": str(tmp_path / "labels" / "*.json")},
    }

    def run(workers: int = 1) -> IncrementalRunner:
        catalog = DataCatalog(
            {
                name: JSONDataset(filepath=str(tmp_path / f"{name}.json"))
                for name in ("model", "report", "labels", "other")
            }
        )
        for key, value in params.items():
            catalog[f"params:{key}"] = MemoryDataset(value)
        runner = IncrementalRunner(
            manifest_path=tmp_path / "manifest.json", packages=("tests",), workers=workers
        )
        runner.run(PIPELINE, catalog)
        return runner

    return tmp_path, run


def _bump_mtime(path: Path) -> None:
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 2_000_000_000))


def test_a_named_file_replaced_in_place_reruns_its_reader_and_downstream(project):
    root, run = project
    assert len(run().last_plan.run) == 4
    weights = root / "weights.pth"
    weights.write_text("new weights")  # same size, same path: only its content says it changed
    _bump_mtime(weights)
    runner = run()
    assert runner.last_plan.run_names == ["read_named_file", "downstream"]
    assert runner.last_plan.reasons["read_named_file"] == f"file '{weights}', which it read, changed"
    assert json.loads((root / "report.json").read_text()) == {"seen": {"weights": "new weights"}}
    assert run().last_plan.run_names == []


def test_touching_a_named_file_without_changing_it_reruns_nothing(project):
    root, run = project
    run()
    _bump_mtime(root / "weights.pth")
    assert run().last_plan.run_names == []


def test_a_named_file_deleted_reruns_its_reader_which_then_says_so(project):
    root, run = project
    run()
    (root / "weights.pth").unlink()
    with pytest.raises(FileNotFoundError, match="weights.pth"):
        run()


def test_a_file_newly_matching_a_declared_pattern_counts(project, caplog):
    root, run = project
    run()
    (root / "labels" / "b.json").write_text("[2]")
    caplog.set_level(logging.INFO)
    runner = run()
    assert runner.last_plan.run_names == ["read_matching_files"]
    assert f"the files matching '{root / 'labels' / '*.json'}', which it read, changed" in caplog.text
    assert json.loads((root / "labels.json").read_text()) == {"labels": ["[1]", "[2]"]}
    (root / "labels" / "a.json").write_text("[3]")
    _bump_mtime(root / "labels" / "a.json")
    assert run().last_plan.run_names == ["read_matching_files"]


def test_a_node_run_in_a_worker_process_reports_what_it_read(project):
    root, run = project
    run(workers=2)
    record = json.loads((root / "manifest.json").read_text())["nodes"]["read_named_file"]
    assert list(record["reads"]) == [str(root / "weights.pth")]
    (root / "weights.pth").write_text("newer weights, longer")
    assert run(workers=2).last_plan.run_names == ["read_named_file", "downstream"]


def test_declaring_outside_a_run_is_a_no_op():
    reads.declare("/nowhere/weights.pth")  # a notebook, or Kedro's SequentialRunner: nothing collects
    with reads.collecting() as read:
        reads.declare("relative/weights.pth")
    assert read == {os.path.abspath("relative/weights.pth")}


def test_list_frames_declares_the_frames_the_catalog_does_not_hold(tmp_path):
    """A Cambridge scene (not under raw_root): its listing and every frame; a raw layout: only the
    frames under a folder symlinked outside raw_root, not those of ``raw_frames``."""
    import cv2
    from tests.support import frame_image, ingestion_params, raw_layout

    from night_pipeline.pipelines.ingestion.nodes import list_frames

    scene = tmp_path / "KingsCollege"
    (scene / "seq1").mkdir(parents=True)
    for i in range(2):
        cv2.imwrite(str(scene / f"seq1/frame{i:05d}.png"), frame_image(120))
    header = "Visual Landmark Dataset V1\nImageFile, Camera Position [X Y Z W P Q R]\n\n"
    (scene / "dataset_train.txt").write_text(
        header + "seq1/frame00000.png 0 0 0 1 0 0 0\nseq1/frame00001.png 1 0 0 1 0 0 0\n"
    )
    params = ingestion_params(tmp_path / "raw", format="cambridge", cambridge_root=str(scene))
    with reads.collecting() as read:
        list_frames(None, None, {}, params)
    assert read == {
        reads.GLOB + str(scene / "dataset_*.txt"),
        str(scene / "seq1/frame00000.png"),
        str(scene / "seq1/frame00001.png"),
    }

    root = tmp_path / "raw"
    traversals, tables = raw_layout(root, n=2)
    (root / "t1" / "cam0").rename(tmp_path / "t1_cam0")
    (root / "t1" / "cam0").symlink_to(tmp_path / "t1_cam0", target_is_directory=True)
    raw_frames = {"t0/cam0/t0_000.png": None, "t0/cam0/t0_001.png": None}  # FrameFolderDataset's keys
    with reads.collecting() as read:
        list_frames(traversals, tables, raw_frames, ingestion_params(root, allow_outside_root=True))
    assert read == {str(root / "t1/cam0/t1_000.png"), str(root / "t1/cam0/t1_001.png")}
