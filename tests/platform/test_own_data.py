"""A user's own drive, as the README says to lay it out: real RobotCar frames, no GPS, no
synthetic truth, no labels. ``kedro run --pipelines ingestion,pairing`` through the command line
in a copy of the project, with ``raw_root`` set in conf/local/globals.yml."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import pandas as pd
import pytest
from tests.support import pinhole_cameras

SAMPLE = Path(__file__).resolve().parents[3] / "shared" / "realdata" / "robotcar_sample"

pytestmark = pytest.mark.skipif(not SAMPLE.is_dir(), reason="shared real data absent")


def _layout(root: Path) -> None:
    """RobotCar's 5 day and 3 night frames in the raw layout; metadata without GPS or poses."""
    rows = {"day": [], "night": []}
    for path in sorted(SAMPLE.glob("*.jpg")):
        trav = "day" if path.name.startswith("db") else "night"
        rel = f"{trav}/cam0/{path.name}"
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(path, root / rel)
        rows[trav].append({"frame_id": f"{trav}_{path.stem}", "camera": "cam0", "file": rel})
    for trav, table in rows.items():
        pd.DataFrame(table).to_csv(root / trav / "metadata.csv", index=False)
    pd.DataFrame({"traversal": ["day", "night"], "condition": ["day", "night"]}).to_csv(
        root / "traversals.csv", index=False
    )
    h, w = cv2.imread(str(root / rows["day"][0]["file"])).shape[:2]
    (root / "cameras.json").write_text(json.dumps(pinhole_cameras({"cam0": (w, h)})))


def test_ingestion_and_pairing_run_on_real_frames_without_gps_or_truth(tmp_path, project_copier):
    project = project_copier(tmp_path / "project")
    raw = tmp_path / "my_drive"
    _layout(raw)
    (project / "conf" / "local" / "globals.yml").write_text(f"raw_root: {raw}\n")
    env = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"}
    done = subprocess.run(
        [sys.executable, "-m", "kedro", "run", "--pipelines", "ingestion,pairing"],
        cwd=project,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    data = project / "data"
    report = json.loads((data / "08_reporting" / "ingestion_report.json").read_text())
    assert report["accepted"] == 8 and report["rejected"] == 0
    pairs = pd.read_parquet(data / "03_primary" / "frame_pairs.parquet")
    assert sorted(pairs["night_frame_id"]) == ["night_query1", "night_query2", "night_query3"]
    assert pairs["day_frame_id"].str.startswith("day_db").all()
    metrics = json.loads((data / "08_reporting" / "pairing_metrics.json").read_text())
    assert metrics["truth"] is None  # no synthetic truth: the metrics say so instead of failing
    assert not (raw / "truth").exists() and not any(raw.rglob("*.tmp"))  # the user's folder untouched
