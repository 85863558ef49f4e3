"""Every incremental case on a tiny pipeline: what runs after each kind of change."""

from __future__ import annotations

import functools
import json
import os

import pytest
from kedro.io import DatasetError
from kedro.pipeline import Node, Pipeline

ALL = ["clean", "featurise", "split", "report", "side"]


def _sorted(names):
    return sorted(names, key=ALL.index)


def test_first_run_runs_everything_and_a_second_run_nothing(tiny):
    assert _sorted(tiny.run()) == ALL
    assert tiny.run() == []
    assert set(tiny.last_plan.skip_names) == set(ALL)
    assert json.loads((tiny.data / "report.json").read_text()) == {"total": (4 + 6 + 8) * 3}


def test_changing_one_parameter_reruns_its_receivers_and_downstream(tiny):
    tiny.run()
    tiny.params["b"] = {"factor": 5}
    assert _sorted(tiny.run()) == ["split", "report", "side"]
    assert "params:b" in tiny.last_plan.reasons["split"]
    tiny.params["a"] = {"offset": 2}
    # clean receives params:a; everything below it runs, side (raw, params:b) does not
    assert _sorted(tiny.run()) == ["clean", "featurise", "split", "report"]
    assert tiny.run() == []


def test_same_parameter_values_in_another_order_change_nothing(tiny):
    tiny.params["b"] = {"factor": 3, "other": 1}
    tiny.run()
    tiny.params["b"] = {"other": 1, "factor": 3}
    assert tiny.run() == []


def test_deleting_an_output_reruns_its_producer_and_downstream(tiny):
    tiny.run()
    (tiny.data / "features.json").unlink()
    ran = _sorted(tiny.run())
    # featurise reads the in-memory 'cleaned': its producer must run too
    assert ran == ["clean", "featurise", "split", "report"]
    assert "in-memory" in tiny.last_plan.reasons["clean"]
    assert "missing" in tiny.last_plan.reasons["featurise"]


def test_deleting_one_partition_reruns_its_producer(tiny):
    tiny.run()
    (tiny.data / "parts" / "part_1.json").unlink()
    assert _sorted(tiny.run()) == ["split", "report"]


def test_editing_an_output_by_hand_reruns_its_producer(tiny):
    tiny.run()
    (tiny.data / "report.json").write_text('{"total": -1}')
    assert tiny.run() == ["report"]
    assert json.loads((tiny.data / "report.json").read_text())["total"] == 54


def test_editing_a_node_function_reruns_that_node_and_downstream(tiny):
    TINY_NODES = tiny.source
    tiny.run()
    tiny.write_nodes(TINY_NODES.replace('return {"total": sum(', 'return {"total": 1 + sum('))
    assert tiny.run() == ["report"]
    assert json.loads((tiny.data / "report.json").read_text())["total"] == 55
    # a helper used by featurise only: featurise and below (and the in-memory producer)
    tiny.write_nodes(TINY_NODES.replace("SCALE = 2", "SCALE = 10"))
    assert _sorted(tiny.run()) == ["clean", "featurise", "split", "report"]


def test_comments_and_formatting_are_not_code_changes(tiny):
    TINY_NODES = tiny.source
    tiny.run()
    tiny.write_nodes(TINY_NODES.replace("def side(raw, params):", "def side(raw,   params):  # a comment"))
    assert tiny.run() == []


def test_touching_an_input_without_changing_it_runs_nothing(tiny):
    tiny.run()
    raw = tiny.data / "raw.json"
    st = raw.stat()
    os.utime(raw, ns=(st.st_atime_ns, st.st_mtime_ns + 5_000_000_000))
    assert tiny.run() == []
    raw.write_text(json.dumps({"values": [1, 2, 3, 4]}))
    assert _sorted(tiny.run()) == ALL


def test_full_run_runs_everything_and_records_it(tiny):
    tiny.run()
    assert _sorted(tiny.run(force=True)) == ALL
    assert tiny.run() == []


def test_a_crash_while_saving_never_leaves_the_output_marked_done(tiny):
    tiny.run()
    tiny.params["b"] = {"factor": 3, "explode_at": 1}
    with pytest.raises(Exception, match="crash while saving"):  # DatasetError wraps it
        tiny.run()
    manifest = json.loads(tiny.manifest.read_text())
    assert "split" not in manifest["nodes"]  # part_0 was written anew, part_1 was not
    # the half-written output is not trusted, even with the old parameters back
    tiny.params["b"] = {"factor": 3}
    assert "split" in tiny.run()
    assert json.loads((tiny.data / "report.json").read_text()) == {"total": 54}
    assert tiny.run() == []


def test_the_manifest_lives_beside_the_data_and_is_valid_json(tiny):
    tiny.run()
    manifest = json.loads(tiny.manifest.read_text())
    assert set(manifest["nodes"]) == set(ALL)
    assert manifest["nodes"]["split"]["outputs"]["parts"]
    assert not list(tiny.manifest.parent.glob("*.tmp"))


def test_a_pipeline_cut_after_in_memory_data_plans_with_its_producer(tiny):
    """``--from-nodes featurise``: featurise reads in-memory ``cleaned``; the runner takes its
    producer from the pipeline the cut came from, runs it only when featurise must run."""
    from kedro.framework.hooks.manager import _create_hook_manager

    from night_pipeline.runners import IncrementalRunner

    assert tiny.run() != []
    full = tiny.pipeline()
    cut = full.from_nodes("featurise")

    def run_cut() -> list[str]:
        runner = IncrementalRunner(
            manifest_path=tiny.manifest, packages=(tiny.package,), source_pipeline=full
        )
        runner.run(cut, tiny.catalog(), hook_manager=_create_hook_manager())
        return runner.last_plan.run_names

    assert run_cut() == []  # up to date: featurise is not re-run for want of its in-memory input
    (tiny.data / "features.json").unlink()
    assert run_cut() == ["clean", "featurise", "split", "report"]
    assert (tiny.data / "features.json").is_file()


def test_unchanged_source_reuses_the_last_plans_code_fingerprints(tiny, monkeypatch):
    from night_pipeline.runners import incremental

    tiny.run()
    fingerprinted = []
    real = incremental.function_fingerprint
    spy = lambda func, package: fingerprinted.append(func) or real(func, package)  # noqa: E731
    monkeypatch.setattr(incremental, "function_fingerprint", spy)
    assert tiny.run() == []
    assert fingerprinted == []  # nothing parsed: the source stamp is the one the manifest holds
    tiny.write_nodes(tiny.source.replace('return {"total": sum(', 'return {"total": 1 + sum('))
    assert tiny.run() == ["report"]
    assert len(fingerprinted) == len(ALL)  # an edit changes the stamp: every node fingerprinted again


def test_a_node_bound_to_another_callable_is_fingerprinted_again(tiny, monkeypatch):
    tiny.run()
    # same node name, same source files (a pipeline built from configuration): only the callable differs
    built = tiny.pipeline
    monkeypatch.setattr(tiny, "pipeline", lambda: built().only_nodes("clean", "featurise", "split", "report")
                        + Pipeline([Node(functools.partial(tiny.module().side), ["raw", "params:b"], "side",
                                         name="side")]))
    assert tiny.run() == ["side"]
    assert "code changed" in tiny.last_plan.reasons["side"]


def _outputs(tiny) -> dict[str, bytes]:
    return {str(p.relative_to(tiny.data)): p.read_bytes() for p in sorted(tiny.data.rglob("*.json"))
            if ".incremental" not in p.parts}


def test_with_two_workers_the_persisted_nodes_run_in_other_processes_with_the_same_results(tiny):
    assert _sorted(tiny.run()) == ALL
    sequential = _outputs(tiny)
    assert _sorted(tiny.run(force=True, workers=2)) == ALL
    in_workers = {r["node"]: r["pid"] for r in tiny.remote_reports}
    # clean makes in-memory data and featurise reads it: both stay here; the rest go to the pool
    assert set(in_workers) == {"split", "report", "side"}
    assert sorted(tiny.remote_starts) == sorted(in_workers)  # each start handed to the hooks
    assert os.getpid() not in in_workers.values()
    assert _outputs(tiny) == sequential
    assert tiny.run(workers=2) == []  # every node recorded as up to date


def test_a_node_failing_in_a_worker_fails_the_run_and_leaves_it_unrecorded(tiny):
    tiny.run()
    tiny.params["b"] = {"factor": 3, "explode_at": 1}
    with pytest.raises(DatasetError, match="crash while saving"):
        tiny.run(workers=2)
    tiny.params["b"] = {"factor": 3}
    # split never finished: it and what reads it run again; side (done beside it) does too,
    # since its parameter changed twice, but clean and featurise stay recorded
    assert _sorted(tiny.run(workers=2)) == ["split", "report", "side"]


def _nodes(*specs: str) -> list[Node]:
    """``"a"`` a one-core node, ``"a*"`` a multicore one."""
    from night_pipeline.parallel import MULTICORE

    return [Node(len, "x", f"out_{s}", name=s.rstrip("*"), tags=[MULTICORE] if s.endswith("*") else [])
            for s in specs]


def test_a_multicore_node_starts_only_on_an_idle_pool_and_then_runs_alone():
    from night_pipeline.runners.incremental import startable

    a, b, big, c = _nodes("a", "b", "big*", "c")
    assert [n.name for n in startable([a, b, c], [], workers=2)] == ["a", "b"]
    assert [n.name for n in startable([big, a], [], workers=2)] == ["big"]  # alone: nothing beside it
    assert startable([big, a], [a], workers=2) == []  # waits for the pool; a does not overtake it
    assert startable([a], [big], workers=2) == []
    assert [n.name for n in startable([a, big], [], workers=2)] == ["a"]
    assert [n.name for n in startable([a, b], [c], workers=3)] == ["a", "b"]
