"""The incremental runner on the project's own pipelines (synthetic + ingestion, conf/test),
through a KedroSession and through the ``kedro run`` command, in a temporary copy of the project."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from kedro.framework.session import KedroSession
from kedro.framework.startup import bootstrap_project

from night_pipeline.hooks import COLUMNS
from night_pipeline.runners import IncrementalRunner

PIPES = ["synthetic", "ingestion"]
INGESTION = {"list_frames", "inspect_frames", "build_frame_index"}


def _timings(project: Path) -> list[dict]:
    with open(project / "data" / "test" / "08_reporting" / "run_timings.csv") as fh:
        return list(csv.DictReader(fh))


def _ran(project: Path) -> set[str]:
    return {r["node"] for r in _timings(project) if r["status"] == "run"}


def _session_run(project: Path, **runtime_params) -> tuple[IncrementalRunner, float]:
    runner = IncrementalRunner()
    cwd = os.getcwd()
    os.chdir(project)
    try:
        t0 = time.perf_counter()
        with KedroSession.create(project_path=project, env="test",
                                 runtime_params=runtime_params or None) as session:
            session.run(pipeline_names=PIPES, runner=runner)
        return runner, time.perf_counter() - t0
    finally:
        os.chdir(cwd)


@pytest.fixture(scope="module")
def project(tmp_path_factory, project_copier):
    root = project_copier(tmp_path_factory.mktemp("platform_project"))
    bootstrap_project(root)
    runner, _ = _session_run(root)
    assert runner.last_plan.skip == []
    return root


def test_a_second_run_skips_every_node_and_the_timings_say_so(project):
    runner, seconds = _session_run(project)
    assert runner.last_plan.run == []
    rows = _timings(project)
    assert list(rows[0]) == COLUMNS
    assert {r["status"] for r in rows} == {"skipped"}
    assert {r["pipeline"] for r in rows} == set(PIPES)
    print(f"second (no-op) run of synthetic+ingestion in conf/test: {seconds:.2f} s")
    assert (project / "data" / "test" / ".incremental" / "manifest.json").is_file()


def test_a_changed_parameter_reruns_the_nodes_receiving_it(project):
    runner, _ = _session_run(project, ingestion={"chunksize": 3})
    assert set(runner.last_plan.run_names) == INGESTION
    assert "params:ingestion" in runner.last_plan.reasons["list_frames"]
    assert _ran(project) == INGESTION
    runner, _ = _session_run(project, ingestion={"chunksize": 3})
    assert runner.last_plan.run == []


def test_a_deleted_output_reruns_its_producer_and_the_in_memory_chain_before_it(project):
    _session_run(project, ingestion={"chunksize": 3})
    (project / "data" / "test" / "02_intermediate" / "frame_index.parquet").unlink()
    runner, _ = _session_run(project, ingestion={"chunksize": 3})
    # build_frame_index reads the in-memory inspection, which needs the in-memory listing
    assert set(runner.last_plan.run_names) == INGESTION
    assert "missing" in runner.last_plan.reasons["build_frame_index"]
    assert (project / "data" / "test" / "02_intermediate" / "frame_index.parquet").is_file()


def test_kedro_run_is_incremental_by_default_and_full_forces_a_run(project):
    env = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"}
    kedro = [sys.executable, "-m", "kedro", "run", "--env", "test", "--pipelines", ",".join(PIPES)]
    done = subprocess.run([*kedro, "--full"], cwd=project, env=env, capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    assert {r["status"] for r in _timings(project)} == {"run"}
    t0 = time.perf_counter()
    done = subprocess.run(kedro, cwd=project, env=env, capture_output=True, text=True, timeout=120,
                          check=False)
    seconds = time.perf_counter() - t0
    assert done.returncode == 0, done.stderr[-3000:]
    assert {r["status"] for r in _timings(project)} == {"skipped"}
    print(f"`kedro run` with nothing changed (conf/test, synthetic+ingestion): {seconds:.2f} s")
