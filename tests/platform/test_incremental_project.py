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


def _insert_statement(path: Path, function: str, statement: str) -> None:
    """Add ``statement`` as the first statement (after the docstring) of ``function`` in ``path``."""
    import ast

    lines = path.read_text().splitlines(keepends=True)
    fn = next(n for n in ast.walk(ast.parse("".join(lines)))
              if isinstance(n, ast.FunctionDef) and n.name == function)
    first = fn.body[0]
    after = first.end_lineno if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
        else first.lineno - 1
    indent = " " * fn.body[-1].col_offset
    lines.insert(after, f"{indent}{statement}\n")
    path.write_text("".join(lines))


def test_editing_a_node_function_of_the_project_reruns_that_node_only(project, tmp_path):
    """The project's package is copied and imported from the copy, which is then edited."""
    import shutil

    import night_pipeline

    src = tmp_path / "src"
    shutil.copytree(Path(night_pipeline.__file__).parent, src / "night_pipeline",
                    ignore=shutil.ignore_patterns("__pycache__"))
    env = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true",
           "PYTHONPATH": os.pathsep.join(filter(None, [str(src), os.environ.get("PYTHONPATH")]))}
    kedro = [sys.executable, "-m", "kedro", "run", "--env", "test", "--pipelines", ",".join(PIPES)]

    def run() -> set[str]:
        done = subprocess.run(kedro, cwd=project, env=env, capture_output=True, text=True, timeout=120,
                              check=False)
        assert done.returncode == 0, done.stderr[-3000:]
        return _ran(project)

    _session_run(project)  # the state of conf/test without runtime parameters
    assert run() == set()  # same code, other place: nothing to do
    # a node whose inputs are all persisted: it alone re-runs
    _insert_statement(src / "night_pipeline" / "pipelines" / "synthetic" / "nodes.py",
                      "compute_nearest_day_truth", "_edited = True  # noqa")
    assert run() == {"compute_nearest_day_truth"}
    assert run() == set()
    # a domain module the ingestion nodes use: they re-run (the in-memory chain together)
    index = src / "night_pipeline" / "ingestion" / "index.py"
    index.write_text(index.read_text() + "\n\ndef _added_helper():\n    return 1\n")
    assert run() == INGESTION


def _raw(project: Path) -> Path:
    return project / "data" / "test" / "01_raw" / "synthetic_drive"


def _report(project: Path) -> dict:
    import json

    return json.loads((project / "data/test/08_reporting/ingestion_report.json").read_text())


def _night_frame(project: Path) -> Path:
    return sorted((_raw(project) / "night_1").rglob("*.png"))[3]


def test_a_frame_changed_in_place_reruns_ingestion_and_is_quarantined(project):
    """The frames are an input of the catalog (raw_frames): their fingerprints cover every file."""
    _session_run(project)
    frame = _night_frame(project)
    good = frame.read_bytes()
    try:
        frame.write_bytes(b"garbage, not an image")
        runner, _ = _session_run(project)
        assert set(runner.last_plan.run_names) == INGESTION  # no synthetic node
        assert "raw_frames" in runner.last_plan.reasons["list_frames"]
        report = _report(project)
        (bad,) = report["rejected_frames"]
        assert bad["path"].endswith(frame.name) and bad["reason"] == "undecodable"
    finally:
        frame.write_bytes(good)
    runner, _ = _session_run(project)
    assert set(runner.last_plan.run_names) == INGESTION
    assert _session_run(project)[0].last_plan.run == []


def test_a_frame_added_or_deleted_reruns_ingestion(project):
    _session_run(project)
    frame = _night_frame(project)
    extra = frame.with_name("stray_" + frame.name)
    extra.write_bytes(frame.read_bytes())
    try:
        runner, _ = _session_run(project)
        assert set(runner.last_plan.run_names) == INGESTION
        report = _report(project)
        assert report["reasons"] == {"frame_without_metadata_row": 1}
    finally:
        extra.unlink()
    good = frame.read_bytes()
    frame.unlink()
    try:
        runner, _ = _session_run(project)
        assert set(runner.last_plan.run_names) == INGESTION
        report = _report(project)
        assert report["reasons"] == {"missing_file": 1}
    finally:
        frame.write_bytes(good)
    _session_run(project)
    assert _session_run(project)[0].last_plan.run == []
