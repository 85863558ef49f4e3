"""A failed or killed run leaves no output that a later cut run can take for current: the outputs
of a node that started and did not finish are marked unfinished in the manifest until it does."""

from __future__ import annotations

import json

import pytest
from kedro.framework.hooks.manager import _create_hook_manager

from night_pipeline.runners import IncrementalRunner


def _run_cut(tiny, *node_names: str) -> IncrementalRunner:
    runner = IncrementalRunner(manifest_path=tiny.manifest, packages=(tiny.package,))
    runner.run(tiny.pipeline().only_nodes(*node_names), tiny.catalog(), hook_manager=_create_hook_manager())
    return runner


def test_a_cut_run_refuses_what_a_failed_node_outside_it_left_on_disk(tiny):
    tiny.run()
    tiny.params["b"] = {"factor": 3, "explode_at": 1}
    with pytest.raises(Exception, match="crash while saving"):
        tiny.run()
    # split failed; report, planned after it, never started: both outputs are out of date
    assert json.loads(tiny.manifest.read_text())["unfinished_outputs"] == {
        "parts": "split",
        "report": "report",
    }
    report_before = (tiny.data / "report.json").read_bytes()
    # `kedro run --nodes report`: parts/ holds part_0 of the failed run and part_1.. of the one before
    with pytest.raises(
        RuntimeError,
        match=r"'parts' \(read by report\): the last run that was to remake it failed or was stopped "
        r"before 'split' finished.*kedro run --to-outputs parts",
    ):
        _run_cut(tiny, "report")
    assert (tiny.data / "report.json").read_bytes() == report_before  # nothing ran
    # what does not read it still runs alone
    tiny.params["b"] = {"factor": 3}
    assert _run_cut(tiny, "side").last_plan.run_names == ["side"]
    # once its producer finished, the cut run is allowed again
    assert "split" in tiny.run()
    assert json.loads(tiny.manifest.read_text())["unfinished_outputs"] == {}
    assert _run_cut(tiny, "report").last_plan.run_names == []


def test_the_mark_is_written_before_the_node_starts_so_a_killed_run_leaves_it(tiny):
    from kedro.framework.hooks import hook_impl

    tiny.run()
    seen = {}

    class ReadTheManifestWhileSplitRuns:
        @hook_impl
        def before_node_run(self, node):
            if node.name == "split":
                seen.update(json.loads(tiny.manifest.read_text()))

    manager = _create_hook_manager()
    manager.register(ReadTheManifestWhileSplitRuns())
    tiny.params["b"] = {"factor": 4}
    runner = IncrementalRunner(manifest_path=tiny.manifest, packages=(tiny.package,))
    runner.run(tiny.pipeline(), tiny.catalog(), hook_manager=manager)
    assert seen["unfinished_outputs"] == {"parts": "split", "report": "report"}  # side ran before split
    assert "split" not in seen["nodes"] and "report" in seen["nodes"]  # report's record kept until it starts
    assert json.loads(tiny.manifest.read_text())["unfinished_outputs"] == {}


def test_a_pipeline_holding_the_failed_producer_reruns_it(tiny):
    tiny.run()
    tiny.params["b"] = {"factor": 3, "explode_at": 1}
    with pytest.raises(Exception, match="crash while saving"):
        tiny.run()
    tiny.params["b"] = {"factor": 3}
    runner = _run_cut(tiny, "split", "report")
    assert runner.last_plan.run_names == ["split", "report"]
    assert json.loads((tiny.data / "report.json").read_text()) == {"total": 54}


def test_a_run_that_fails_upstream_marks_what_it_never_reached(tiny):
    tiny.run()
    tiny.params["a"] = {"offset": "one"}  # clean fails: featurise, split and report never start
    with pytest.raises(TypeError):
        tiny.run()
    unfinished = json.loads(tiny.manifest.read_text())["unfinished_outputs"]
    assert unfinished == {"cleaned": "clean", "features": "featurise", "parts": "split", "report": "report"}
    # `kedro run --nodes split,report`: features.json is the run's before the parameter changed
    with pytest.raises(RuntimeError, match=r"'features' \(read by split\).*before 'featurise' finished"):
        _run_cut(tiny, "split", "report")
    assert _run_cut(tiny, "side").last_plan.run_names == []  # reads nothing marked


def test_a_mark_left_on_a_node_found_up_to_date_is_cleared(tiny):
    from night_pipeline.incremental.manifest import Manifest

    tiny.run()
    Manifest(tiny.manifest).planned({"parts": "split", "report": "report"})  # a run killed before split
    with pytest.raises(RuntimeError, match="before 'split' finished"):
        _run_cut(tiny, "report")
    assert tiny.run() == []  # nothing changed since split and report were recorded: current after all
    assert json.loads(tiny.manifest.read_text())["unfinished_outputs"] == {}
    assert _run_cut(tiny, "report").last_plan.run_names == []


def test_a_node_failing_in_a_worker_process_leaves_its_outputs_marked(tiny):
    tiny.run(workers=2)
    tiny.params["b"] = {"factor": 3, "explode_at": 1}
    with pytest.raises(Exception, match="crash while saving"):
        tiny.run(workers=2)
    unfinished = json.loads(tiny.manifest.read_text())["unfinished_outputs"]
    assert unfinished == {"parts": "split", "report": "report"}  # side, beside it, finished
    with pytest.raises(RuntimeError, match=r"'parts' \(read by report\)"):
        _run_cut(tiny, "report")
