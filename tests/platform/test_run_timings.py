"""The run-timings file and the check of a run's totals against the README's stage budgets."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np
import pytest

from night_pipeline.hooks import COLUMNS, compare_with_budgets, parse_stage_budgets, stage_of_nodes

PROJECT_ROOT = Path(__file__).resolve().parents[2]
README = PROJECT_ROOT / "README.md"
BASE_TIMINGS = PROJECT_ROOT / "data" / "08_reporting" / "run_timings.csv"
COMMITTED_BASE_TIMINGS = PROJECT_ROOT / "docs" / "results" / "base_run" / "run_timings.csv"


def test_the_readme_budget_table_parses():
    budgets = parse_stage_budgets(README.read_text())
    assert budgets["synthetic"] == 72 and budgets["ingestion"] == 12 and budgets["segmentation"] == 360
    assert budgets["mapping"] == 90 and budgets["map_localization"] == 150
    assert "total" not in {k.lower() for k in budgets}
    assert sum(budgets.values()) <= 20 * 60  # the demo run's promise


def test_the_parser_reads_units_and_stops_at_the_table_end():
    text = "# x\n### Stage budgets of conf/base\n\n| stage | budget |\n| --- | --- |\n| a | 30 s |\n" \
           "| b | 1.5 min |\n| **total** | **2 min** |\n\nlater | not | a row\n"
    assert parse_stage_budgets(text) == {"a": 30.0, "b": 90.0}
    with pytest.raises(ValueError, match="no heading"):
        parse_stage_budgets("# nothing here\n")


def test_totals_per_stage_are_compared_with_the_budgets():
    rows = [
        {"pipeline": "a", "status": "run", "wall_s": 20},
        {"pipeline": "a", "status": "run", "wall_s": 15},
        {"pipeline": "b", "status": "run", "wall_s": 10},
        {"pipeline": "c", "status": "skipped", "wall_s": 0},
    ]
    out = {r["stage"]: r for r in compare_with_budgets(rows, {"a": 30, "b": 60})}
    assert out["a"]["within"] is False and out["a"]["wall_s"] == 35
    assert out["b"]["within"] is True
    assert out["c"]["budget_s"] is None and out["c"]["complete"] is False


def test_nodes_belong_to_their_smallest_pipeline():
    class P:
        def __init__(self, *names):
            self.nodes = [type("N", (), {"name": n})() for n in names]

    pipes = {"__default__": P("a", "b", "c"), "from_x": P("b", "c"), "x": P("b", "c"), "s": P("a")}
    assert stage_of_nodes(pipes, packages={"x", "s"}) == {"a": "s", "b": "x", "c": "x"}


def test_a_session_run_writes_the_timings_file(tmp_path, project_copier):
    """The hook works with Kedro's own runner too (the end-to-end test's way of running)."""
    import os

    from kedro.framework.session import KedroSession
    from kedro.framework.startup import bootstrap_project

    project = project_copier(tmp_path / "p")
    bootstrap_project(project)
    cwd = os.getcwd()
    os.chdir(project)
    try:
        with KedroSession.create(project_path=project, env="test") as session:
            session.run(pipeline_names=["synthetic"])
    finally:
        os.chdir(cwd)
    with open(project / "data" / "test" / "08_reporting" / "run_timings.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == COLUMNS
    assert {r["status"] for r in rows} == {"run"} and {r["pipeline"] for r in rows} == {"synthetic"}
    render = next(r for r in rows if r["node"] == "render_synthetic_frames")
    assert float(render["wall_s"]) > 0 and float(render["peak_rss_mb"]) > 10 and float(render["cpu_s"]) > 0
    assert compare_with_budgets(rows, parse_stage_budgets(README.read_text()))[0]["stage"] == "synthetic"
    # beside it, the libraries the outputs were made with (a part of __default__, the first run)
    record = json.loads((project / "data" / "test" / "08_reporting" / "environment.json").read_text())
    assert set(record) == {"libraries"} and record["libraries"]["numpy"] == np.__version__


def test_until_the_run_ends_the_file_holds_each_node_as_it_stands(tmp_path):
    """Written at every node's start and end (a stopped run's last word): a node timed in a worker
    process counts as run, one started here as running, the rest as pending; the end's table
    replaces it."""
    from kedro.pipeline import Node, Pipeline

    from night_pipeline.hooks import RunTimingsHooks

    def step(x):
        return x

    pipe = Pipeline([Node(step, "a", "b", name="first"), Node(step, "b", "c", name="second"),
                     Node(step, "c", "d", name="third"), Node(step, "a", "e", name="fourth")])
    hooks = RunTimingsHooks()
    hooks.data_root = str(tmp_path)
    hooks.before_pipeline_run({"run_id": "r1", "runner": "IncrementalRunner"}, pipe, None)
    path = tmp_path / "08_reporting" / "run_timings.csv"

    def table():
        with open(path) as fh:
            return {r["node"]: r for r in csv.DictReader(fh)}

    hooks.record_remote_node({"node": "first", "wall_s": 2.5, "cpu_s": 4.0, "peak_rss_mb": 90.0,
                              "started": "2026-12-25T10:00:00+00:00"})
    assert {n: r["status"] for n, r in table().items()} == {"first": "run", "second": "pending",
                                                            "third": "pending", "fourth": "pending"}
    assert float(table()["first"]["wall_s"]) == 2.5 and table()["first"]["run_id"] == "r1"
    second = next(n for n in pipe.nodes if n.name == "second")
    hooks.before_node_run(second)
    assert table()["second"]["status"] == "running" and table()["second"]["started"]
    hooks.after_dataset_saved("c", second)
    assert [table()[n]["status"] for n in ("second", "third")] == ["run", "pending"]
    hooks.record_remote_start({"node": "third"})  # the pool's news that it started in a worker
    assert table()["third"]["status"] == "running" and table()["third"]["started"]
    hooks.record_remote_start({"node": "fourth"})
    hooks.record_remote_left_out({"node": "fourth"})  # a stage its worker left out: not a failure
    assert table()["fourth"]["status"] == "left_out"
    hooks.on_pipeline_error()  # the end: started in a worker and never reported is failed
    status = {n: r["status"] for n, r in table().items()}
    assert status == {"first": "run", "second": "run", "third": "failed", "fourth": "left_out"}


def test_the_committed_base_run_keeps_the_readme_budgets():
    """The run whose figures the README's "measured" column quotes (docs/results/base_run): every
    stage it ran in full is within its budget (this one never skips in a checkout)."""
    with open(COMMITTED_BASE_TIMINGS) as fh:
        rows = list(csv.DictReader(fh))
    report = compare_with_budgets(rows, parse_stage_budgets(README.read_text()))
    complete = {r["stage"] for r in report if r["complete"] and r["budget_s"] is not None}
    assert {"synthetic", "segmentation", "translation", "evaluation", "localization"} <= complete
    assert [r for r in report if r["stage"] in complete and not r["within"]] == []


def test_a_full_base_run_keeps_the_stage_budgets():
    """A run of one's own, named on purpose (``NIGHT_PIPELINE_RUN_TIMINGS=data/08_reporting/
    run_timings.csv`` after ``kedro run --full``): whatever run data/ happens to hold (stale, partial,
    another profile's) decides nothing. Named, the file must exist and have run every stage in full."""
    named = os.environ.get("NIGHT_PIPELINE_RUN_TIMINGS")
    if not named:
        pytest.skip(f"set NIGHT_PIPELINE_RUN_TIMINGS (e.g. {BASE_TIMINGS}) to check a run of your own")
    path = Path(named) if Path(named).is_absolute() else PROJECT_ROOT / named
    assert path.is_file(), f"NIGHT_PIPELINE_RUN_TIMINGS names {path}, which does not exist"
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    budgets = parse_stage_budgets(README.read_text())
    report = compare_with_budgets(rows, budgets)
    budgeted = [r for r in report if r["budget_s"] is not None]
    absent = sorted(set(budgets) - {r["stage"] for r in budgeted})
    assert not absent, f"{path}: no row of the budgeted stage(s) {absent}: not a full conf/base run"
    partial = [r["stage"] for r in budgeted if not r["complete"]]
    assert not partial, f"{path}: stages {partial} skipped nodes; their totals need `kedro run --full`"
    over = [r for r in budgeted if not r["within"]]
    assert not over, over
