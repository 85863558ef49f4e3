"""A stage the data cannot feed is left out of an incremental run, with its dependants; nodes
tagged ``reads_absent_inputs`` read its optional outputs as absent (never as a stale file)."""

from __future__ import annotations

import json
import logging

import pytest
from kedro.io import DataCatalog, MemoryDataset
from kedro.pipeline import Node, Pipeline
from kedro.runner import SequentialRunner
from kedro_datasets.json import JSONDataset

from night_pipeline.datasets.optional_dataset import OptionalDataset
from night_pipeline.runners import IncrementalRunner
from night_pipeline.stages import READS_ABSENT, StageSkipped


def labelled_stage(labels: bool) -> dict:
    if not labels:
        raise StageSkipped("segmentation", "no labels; add labels")
    return {"model": 1}


def uses_the_model(model: dict) -> dict:
    return {"instances": model["model"] * 10}


def reads_what_exists(model: dict | None, frames: dict) -> dict:
    return {"model": model, "frames": frames["n"]}


def frames_only(raw: dict) -> dict:
    return {"n": raw["n"] + 1}


PIPELINE = Pipeline(
    [
        Node(labelled_stage, "params:labels", "model", name="labelled_stage"),
        Node(uses_the_model, "model", "instances", name="uses_the_model"),
        Node(frames_only, "raw", "frames", name="frames_only"),
        Node(reads_what_exists, ["model", "frames"], "report", name="report", tags=[READS_ABSENT]),
    ]
)


def _catalog(tmp_path, labels: bool) -> DataCatalog:
    files = {n: JSONDataset(filepath=str(tmp_path / f"{n}.json")) for n in ("instances", "frames", "report")}
    return DataCatalog(
        {
            "params:labels": MemoryDataset(labels),
            "raw": JSONDataset(filepath=str(tmp_path / "raw.json")),
            "model": OptionalDataset({"type": "json.JSONDataset", "filepath": str(tmp_path / "model.json")}),
            **files,
        }
    )


@pytest.fixture
def run(tmp_path):
    (tmp_path / "raw.json").write_text(json.dumps({"n": 4}))

    def _run(labels: bool) -> IncrementalRunner:
        runner = IncrementalRunner(manifest_path=tmp_path / "manifest.json", packages=("tests",))
        runner.run(PIPELINE, _catalog(tmp_path, labels))
        return runner

    return _run


def test_a_skipped_stage_leaves_out_its_dependants_and_the_rest_runs(tmp_path, run, caplog):
    caplog.set_level(logging.INFO)
    runner = run(labels=False)
    assert runner.last_plan.left_out == {
        "labelled_stage": "no labels; add labels",
        "uses_the_model": "needs 'model', which left-out 'labelled_stage' makes",
    }
    assert not (tmp_path / "model.json").exists() and not (tmp_path / "instances.json").exists()
    assert json.loads((tmp_path / "report.json").read_text()) == {"model": None, "frames": 5}
    said = [r.getMessage() for r in caplog.records]
    assert "Left out labelled_stage: no labels; add labels" in said
    assert not any("failed with error" in m for m in said)  # a decision, not a failure
    # the same inputs: the same decision, without running anything
    again = run(labels=False)
    assert again.last_plan.run_names == []
    assert set(again.last_plan.left_out) == {"labelled_stage", "uses_the_model"}


def test_a_stale_output_of_a_left_out_stage_is_read_as_absent(tmp_path, run):
    (tmp_path / "model.json").write_text(json.dumps({"model": "stale, from an earlier drive"}))
    run(labels=False)
    assert json.loads((tmp_path / "report.json").read_text())["model"] is None
    assert not (tmp_path / "instances.json").exists()


def test_once_the_data_can_feed_the_stage_it_runs_and_so_do_its_dependants(tmp_path, run):
    run(labels=False)
    runner = run(labels=True)
    assert sorted(runner.last_plan.run_names) == ["labelled_stage", "report", "uses_the_model"]
    assert runner.last_plan.left_out == {}
    assert json.loads((tmp_path / "instances.json").read_text()) == {"instances": 10}
    assert json.loads((tmp_path / "report.json").read_text()) == {"model": {"model": 1}, "frames": 5}


def test_a_cut_pipeline_leaves_out_what_needs_a_stage_left_out_before_it(tmp_path, run):
    """``kedro run --pipelines <downstream>`` after a run that left a stage out: the file of an
    earlier run under its output is not what the stage would make now."""
    run(labels=True)  # model.json and instances.json exist
    run(labels=False)  # now the stage is left out; a stale model.json stays on disk
    (tmp_path / "model.json").write_text(json.dumps({"model": "stale, from an earlier drive"}))
    downstream = PIPELINE.only_nodes("uses_the_model", "report", "frames_only")
    runner = IncrementalRunner(manifest_path=tmp_path / "manifest.json", packages=("tests",), force=True)
    runner.run(downstream, _catalog(tmp_path, labels=False))
    assert runner.last_plan.left_out == {
        "uses_the_model": "needs 'model', which left-out 'labelled_stage' makes"}
    assert json.loads((tmp_path / "report.json").read_text())["model"] is None


def test_another_runner_stops_at_the_stage_and_says_how_to_go_on(tmp_path):
    (tmp_path / "raw.json").write_text(json.dumps({"n": 4}))
    with pytest.raises(StageSkipped, match=r"segmentation left out: no labels; add labels\. The default "):
        SequentialRunner().run(PIPELINE, _catalog(tmp_path, labels=False))


def test_a_parameter_the_configuration_lacks_is_named(tmp_path):
    """Kedro's empty MemoryDataset would say only "Data for MemoryDataset has not been saved yet"."""
    pipeline = Pipeline([Node(frames_only, "params:frames.block", "frames", name="frames_only")])
    catalog = DataCatalog({"frames": JSONDataset(filepath=str(tmp_path / "frames.json"))})
    runner = IncrementalRunner(manifest_path=tmp_path / "manifest.json", packages=("tests",))
    with pytest.raises(ValueError, match=r"parameter 'frames.block', an input of the pipeline, is not"):
        runner.run(pipeline, catalog)


def test_each_left_out_stage_logs_one_info_line_and_no_error_even_in_a_worker(tmp_path, caplog, capfd):
    """With ``workers=2`` the stage runs in a spawned worker, where Kedro's node would log its
    ``StageSkipped`` as ``ERROR Node ... failed`` (an own-data run printed five such lines)."""
    caplog.set_level(logging.INFO)
    (tmp_path / "raw.json").write_text(json.dumps({"n": 4}))
    runner = IncrementalRunner(manifest_path=tmp_path / "manifest.json", packages=("tests",), workers=2)
    runner.run(PIPELINE, _catalog(tmp_path, labels=False))
    assert runner.last_plan.left_out.keys() == {"labelled_stage", "uses_the_model"}
    assert [r for r in caplog.records if r.levelno >= logging.WARNING] == []
    said = [(r.levelname, r.getMessage()) for r in caplog.records]
    left_out = [(level, m) for level, m in said if m.startswith("Left out")]
    assert left_out == [
        ("INFO", "Left out labelled_stage: no labels; add labels"),
        ("INFO", "Left out uses_the_model: needs 'model', which left-out 'labelled_stage' makes"),
    ]
    worker_log = "".join(capfd.readouterr())  # the workers' console (rich writes to stdout)
    assert "Running node: labelled_stage" in worker_log
    assert "failed with error" not in worker_log and "ERROR" not in worker_log
