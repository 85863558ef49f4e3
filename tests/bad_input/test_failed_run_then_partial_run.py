"""A run that failed in ingestion (deleted frames pushed the quarantined share over
``ingestion.max_bad_fraction``) left the previous run's ``frame_index.parquet`` on disk, and
``kedro run --pipelines pairing`` paired from it — frames that no longer exist included. The
runner marks the outputs of every node it plans to remake unfinished until that node is recorded:
the cut run is refused, naming ``frame_index`` and the node that did not finish, and runs again once
ingestion has."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from tests.bad_input.stale_project import StaleProject

from night_pipeline.pipelines.ingestion.pipeline import create_pipeline as ingestion
from night_pipeline.pipelines.pairing.pipeline import create_pipeline as pairing

PAIRING = {"pair_night_with_day", "pair_night_with_control_day", "pair_by_gps_only", "evaluate_pairs"}


@pytest.fixture
def project(tmp_path):
    p = StaleProject(tmp_path)
    p.overrides["ingestion"] = {"workers": 1}  # max_bad_fraction: conf/base's 0.2
    return p


def _manifest(p) -> dict:
    return json.loads((p.data / ".incremental" / "manifest.json").read_text())


def test_a_partial_run_after_a_failed_ingestion_refuses_the_old_frame_index(project):
    p = project
    p.run(ingestion() + pairing())
    pairs = p.data / "03_primary" / "frame_pairs.parquet"
    pairs_before = pairs.read_bytes()
    assert set(pd.read_parquet(pairs)["night_frame_id"]) == {f"t1_{i:03d}" for i in range(6)}
    assert "t1_001" in set(pd.read_parquet(p.data / "02_intermediate" / "frame_index.parquet")["frame_id"])
    for i in (1, 2, 3):  # 3 of 12 frames: 25 % quarantined, over 20 %
        (p.raw / "t1" / "cam0" / f"t1_{i:03d}.png").unlink()
    with pytest.raises(ValueError, match="max_bad_fraction"):
        p.run(ingestion() + pairing())
    assert _manifest(p)["unfinished_outputs"]["frame_index"] == "build_frame_index"
    # the old listing is still there, and names the deleted frames
    assert "t1_001" in set(pd.read_parquet(p.data / "02_intermediate" / "frame_index.parquet")["frame_id"])

    with pytest.raises(RuntimeError) as refused:  # kedro run --pipelines pairing
        p.run(pairing())
    message = str(refused.value)
    assert "'frame_index' (read by " in message
    assert (
        "before 'build_frame_index' finished" in message and "kedro run --to-outputs frame_index" in message
    )
    assert p.ran == [] and pairs.read_bytes() == pairs_before  # nothing ran, nothing rewritten

    p.overrides["ingestion"]["max_bad_fraction"] = 0.3  # the user accepts the loss: ingestion finishes
    p.run(ingestion())
    assert "frame_index" not in _manifest(p)["unfinished_outputs"]
    p.run(pairing())
    assert set(p.ran) == PAIRING  # now from the new frame_index
    assert set(pd.read_parquet(pairs)["night_frame_id"]) == {"t1_000", "t1_004", "t1_005"}


def test_a_failure_before_the_index_node_started_still_marks_the_index(project):
    p = project
    p.run(ingestion() + pairing())
    (p.raw / "t1" / "metadata.csv").write_text("frame_id\nt1_000\n")  # list_frames fails: columns missing
    with pytest.raises(Exception, match="metadata"):
        p.run(ingestion() + pairing())
    assert _manifest(p)["unfinished_outputs"]["frame_index"] == "build_frame_index"  # it never started
    assert "build_frame_index" in _manifest(p)["nodes"]  # its record stays: a revert finds it current
    with pytest.raises(RuntimeError, match=r"'frame_index' \(read by .*before 'build_frame_index' finished"):
        p.run(pairing())
    assert p.ran == []
