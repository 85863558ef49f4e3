"""Every registered pipeline loads as `kedro run --pipelines <name>` loads it: Kedro imports only
the module a run names, so a composite assembled only inside the registry would not be found."""

from __future__ import annotations

from pathlib import Path

import pytest
from kedro.framework.project import pipelines
from kedro.framework.startup import bootstrap_project

PROJECT_ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def registry():
    bootstrap_project(PROJECT_ROOT)
    pipelines.set_requested(None)
    everything = {name: {n.name for n in p.nodes} for name, p in dict(pipelines).items()}
    yield everything
    pipelines.set_requested(None)


def test_the_composites_are_registered_and_not_part_of_the_default(registry):
    assert {"from_ingestion", "paper", "mapping", "map_localization"} <= set(registry)
    stages = set().union(*(nodes for name, nodes in registry.items()
                           if name not in {"__default__", "from_ingestion", "paper"}))
    assert registry["__default__"] == stages
    assert registry["from_ingestion"] == stages - registry["synthetic"]
    assert {n for n in registry["paper"] if n.startswith(("semantic.", "dynamic."))}
    assert not any(n.startswith(("semantic.", "dynamic.")) for n in registry["__default__"])


@pytest.mark.parametrize("name", ["from_ingestion", "paper", "mapping", "map_localization", "ingestion"])
def test_a_pipeline_loaded_alone_is_the_registered_one(registry, name):
    try:
        pipelines.set_requested([name])
        alone = {n.name for n in pipelines[name].nodes}
    finally:
        pipelines.set_requested(None)
    assert alone == registry[name]


def test_a_composite_run_books_each_node_to_its_stage(registry):
    from night_pipeline.hooks import stage_of_nodes
    from night_pipeline.pipelines import stage_pipelines

    try:
        pipelines.set_requested(["from_ingestion"])
        loaded = dict(pipelines)
    finally:
        pipelines.set_requested(None)
    stages = stage_of_nodes({**stage_pipelines(), **loaded})
    assert stages["build_day_map"] == "mapping" and stages["list_frames"] == "ingestion"
    assert set(stages.values()) <= set(registry) - {"__default__", "from_ingestion", "paper"}
