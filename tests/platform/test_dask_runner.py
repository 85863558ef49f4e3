"""The Dask runner on a LocalCluster of two worker processes, and its persistence precondition."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from kedro.io import DataCatalog, MemoryDataset
from kedro.pipeline import Node, Pipeline

from night_pipeline.runners.dask_runner import DaskRunner, NotPersistedError, check_persisted

HERE = str(Path(__file__).parent)
sys.path.insert(0, HERE)
import dask_nodes  # noqa: E402  (the workers import it too: see the fixture)

sys.path.remove(HERE)
N_PARTS = 6


def _pipeline() -> Pipeline:
    nodes = [Node(dask_nodes.make_part, f"params:seed_{i}", f"part_{i}", name=f"make_part_{i}")
             for i in range(N_PARTS)]
    nodes.append(Node(dask_nodes.join, [f"part_{i}" for i in range(N_PARTS)], "joined", name="join"))
    return Pipeline(nodes)


def _catalog(root) -> DataCatalog:
    config = {f"part_{i}": {"type": "json.JSONDataset", "filepath": str(root / f"part_{i}.json")}
              for i in range(N_PARTS)}
    config["joined"] = {"type": "json.JSONDataset", "filepath": str(root / "joined.json")}
    catalog = DataCatalog.from_config(config)
    for i in range(N_PARTS):
        catalog[f"params:seed_{i}"] = MemoryDataset(i)
    return catalog


@pytest.fixture
def workers_see_the_test_nodes(monkeypatch):
    """Worker processes are spawned with the parent's ``sys.path``: they import the nodes from there."""
    monkeypatch.syspath_prepend(HERE)


def test_every_node_runs_as_a_task_and_both_workers_take_some(
    tmp_path, workers_see_the_test_nodes, monkeypatch
):
    (tmp_path / "rendezvous").mkdir()  # each part waits for a second worker (see dask_nodes)
    monkeypatch.setenv(dask_nodes.RENDEZVOUS, str(tmp_path / "rendezvous"))
    from kedro.framework.hooks.manager import _create_hook_manager

    from night_pipeline.hooks import RunTimingsHooks

    timings, hook_manager = RunTimingsHooks(), _create_hook_manager()
    hook_manager.register(timings)
    runner = DaskRunner(n_workers=2)
    runner.run(_pipeline(), _catalog(tmp_path), hook_manager)
    joined = json.loads((tmp_path / "joined.json").read_text())
    assert joined["total"] == sum(i * i for i in range(N_PARTS))
    assert set(runner.node_reports) == {f"make_part_{i}" for i in range(N_PARTS)} | {"join"}
    workers = {r["worker"] for r in runner.node_reports.values()}
    pids = {r["pid"] for r in runner.node_reports.values()}
    assert len(workers) == 2 and len(pids) == 2, runner.node_reports
    assert set(joined["pids"]) <= pids
    # the workers' timings reach the session's run-timings hook in this process
    assert set(timings.remote) == set(runner.node_reports)


def test_in_memory_intermediates_are_refused_with_their_names(tiny):
    with pytest.raises(NotPersistedError, match=r"cleaned \(made by clean; read by featurise\)"):
        DaskRunner().run(tiny.pipeline(), tiny.catalog())


def test_a_persisted_pipeline_passes_the_check(tmp_path):
    check_persisted(_pipeline(), _catalog(tmp_path))


def test_the_projects_default_pipeline_names_its_in_memory_datasets(tmp_path, project_catalog):
    from night_pipeline.pipeline_registry import register_pipelines
    from night_pipeline.runners.dask_runner import non_persisted_intermediates

    catalog = project_catalog(tmp_path / "p", "test")
    default = register_pipelines()["__default__"]
    missing = non_persisted_intermediates(default, catalog)
    assert {"synthetic_world", "ingestion_listing", "ingestion_inspection"} <= set(missing)
    assert missing["ingestion_listing"] == (["list_frames"], ["inspect_frames"])
    with pytest.raises(NotPersistedError, match="ingestion_listing"):
        check_persisted(default, catalog)
