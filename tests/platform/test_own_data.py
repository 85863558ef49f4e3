"""A user's own drive, as the README says to lay it out: real frames, no GPS, no synthetic truth,
no labels, no poses. ``kedro run --pipelines from_ingestion`` through the command line in a copy
of the project, with ``raw_root`` set in conf/local/globals.yml: every stage that needs no labels
runs, the others are left out with their reason."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from tests.support import REALDATA, require_realdata, sample_layout

SAMPLE = REALDATA / "robotcar_sample"
AACHEN = REALDATA / "aachen_sample"


@pytest.fixture(autouse=True)
def _real_data():
    """Skipped where ../shared/realdata is absent, failed where CI=true (tests.support.require_realdata)."""
    require_realdata(SAMPLE, AACHEN)


TRAINING_FREE = {"night_input", "histogram_matching", "clahe", "gamma_clahe"}


def _kedro_run(project: Path, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true", "COLUMNS": "250"}
    return subprocess.run(
        [sys.executable, "-m", "kedro", "run", *args],
        cwd=project,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


def _own_drive(tmp_path, project_copier, sample=SAMPLE, day_prefix="db", local_parameters=""):
    project = project_copier(tmp_path / "project")
    raw = tmp_path / "my_drive"
    sample_layout(raw, sample, day_prefix)
    (project / "conf" / "local" / "globals.yml").write_text(f"raw_root: {raw}\n")
    if local_parameters:
        (project / "conf" / "local" / "parameters.yml").write_text(local_parameters)
    return project, raw


def test_the_labels_free_path_runs_end_to_end_on_robotcar_frames(tmp_path, project_copier):
    project, raw = _own_drive(tmp_path, project_copier)
    done = _kedro_run(project, "--pipelines", "from_ingestion")
    assert done.returncode == 0, (done.stdout + done.stderr)[-4000:]
    data = project / "data"
    report = json.loads((data / "08_reporting" / "ingestion_report.json").read_text())
    assert report["accepted"] == 8 and report["rejected"] == 0
    pairs = pd.read_parquet(data / "03_primary" / "frame_pairs.parquet")
    assert sorted(pairs["night_frame_id"]) == ["night_query1", "night_query2", "night_query3"]
    assert pairs["day_frame_id"].str.startswith("day_db").all()
    assert set(pairs["status"]) <= {"verified", "unverified", "unpaired"} and pairs["status"].notna().all()
    metrics = json.loads((data / "08_reporting" / "pairing_metrics.json").read_text())
    assert metrics["truth"] is None  # no synthetic truth: the metrics say so instead of failing
    plan = json.loads((data / "08_reporting" / "stage_plan.json").read_text())
    assert {g for g, d in plan.items() if not d["runs"]} == {
        "segmentation",
        "segmentation_metrics",
        "pose_regression",
        "mapping",
        "protocol:known_map",  # RobotCar's sample has one night drive
    }
    table = pd.read_csv(data / "08_reporting" / "frame_matching_table.csv")
    assert set(table["method"]) == TRAINING_FREE  # 1 night training frame: the learned ones left out
    assert table["frames"].min() >= 1 and np.isfinite(table["aligned_matches"]).all()
    assert table.set_index("method").loc["night_input", "aligned_matches"] > 0  # real matches, not noise
    log = done.stdout + done.stderr
    for node in (
        "detector.train_segmentation_model",
        "build_day_map",
        "train_pose_models_ut",
        "unseen_places.extract_patch_pairs",
        "known_map.split_for_protocol",  # RobotCar's sample has one night drive
    ):
        assert f"Left out {node}: " in log, node
    assert "global_pix2pix left out: 1 night training image(s) of frame_pairs" in log
    page = (data / "08_reporting" / "report.html").read_text()
    assert "<h2>Left out of this run</h2>" in page and f"ingestion ran on {raw}" in page
    assert "segmentation is left out: no instance label on a training frame" in page
    known_map = "<b>protocol:known_map</b> (needs the night traversals it names): night traversal(s) ["
    assert known_map in page and "night_2&#x27;] not in this drive" in page
    assert "evaluation ran on" in page and "on whole frames only" in page
    assert not (raw / "truth").exists() and not any(raw.rglob("*.tmp"))  # the user's folder untouched
    # a second run has nothing to do: the left-out stages are remembered as such
    again = _kedro_run(project, "--pipelines", "from_ingestion")
    assert again.returncode == 0 and "Will run" not in again.stdout + again.stderr


def test_the_aachen_sample_runs_to_a_report_that_says_its_night_frame_cannot_be_scored(
    tmp_path, project_copier
):
    """One night frame, day and night frames of different sizes, every frame in the test split
    (nothing to train on). Pairing gives the night frame a day frame but cannot verify it (real
    Aachen night: under 12 homography inliers with ORB on CLAHE frames), so whole-frame scoring
    is left out with that reason, and the run still ends in a report."""
    split = "annotation:\n  split:\n    fractions: {train: 0.0, val: 0.0, test: 1.0}\n"
    project, _ = _own_drive(tmp_path, project_copier, AACHEN, "ref", split)
    done = _kedro_run(project, "--pipelines", "from_ingestion")
    assert done.returncode == 0, (done.stdout + done.stderr)[-4000:]
    data = project / "data"
    report = json.loads((data / "08_reporting" / "ingestion_report.json").read_text())
    assert report["traversals"]["night"]["sizes"] != report["traversals"]["day"]["sizes"]
    pairs = pd.read_parquet(data / "03_primary" / "frame_pairs.parquet")
    assert list(pairs["night_frame_id"]) == ["night_query"] and pairs["day_frame_id"].iloc[0].startswith(
        "day_ref"
    )
    assert pairs["status"].iloc[0] == "unverified" and pairs["inliers"].iloc[0] < 12
    log = done.stdout + done.stderr
    assert "todaygan left out: it fits on unpaired_frames and this run has none" in log
    said = "Left out unseen_places.score_frames: no converted night test frame with a verified day pair"
    assert said in log
    assert not (data / "08_reporting" / "frame_matching_table.csv").exists()
    page = (data / "08_reporting" / "report.html").read_text()
    assert "<h2>Left out of this run</h2>" in page
    assert "no night test frame has a verified day pair to score against" in page
