"""``OptionalDataset``: an absent optional input loads as its default, and the incremental runner
treats absence as a state (runs once, then skips, and runs again when the file appears)."""

from __future__ import annotations

import pandas as pd
from kedro.io import DataCatalog
from kedro.pipeline import Node, Pipeline

from night_pipeline.datasets.optional_dataset import OptionalDataset
from night_pipeline.runners import IncrementalRunner


def _truth(path):
    return OptionalDataset(
        dataset={"type": "pandas.CSVDataset", "filepath": str(path), "save_args": {"index": False}}
    )


def test_absent_loads_the_default_and_present_loads_the_file(tmp_path):
    dataset = _truth(tmp_path / "truth.csv")
    assert dataset.load() is None and dataset.exists()
    dataset.save(pd.DataFrame({"a": [1, 2]}))
    assert dataset.load()["a"].tolist() == [1, 2]
    assert OptionalDataset(
        dataset={"type": "json.JSONDataset", "filepath": str(tmp_path / "x.json")}, default={"rows": []}
    ).load() == {"rows": []}


def _count_rows(truth):
    return {"rows": None if truth is None else len(truth)}


def test_the_runner_runs_once_on_absence_and_again_when_the_file_appears(tmp_path):
    path = tmp_path / "truth.csv"

    def run() -> tuple[list[str], dict]:
        catalog = DataCatalog({"truth": _truth(path), "out": _json(tmp_path / "out.json")})
        pipeline = Pipeline([Node(_count_rows, "truth", "out", name="count_rows")])
        runner = IncrementalRunner(manifest_path=tmp_path / "manifest.json", packages=("tests",))
        runner.run(pipeline, catalog)
        return runner.last_plan.run_names, catalog.load("out")

    assert run() == (["count_rows"], {"rows": None})
    assert run()[0] == []  # absent again: nothing to do
    pd.DataFrame({"a": [1, 2, 3]}).to_csv(path, index=False)
    assert run() == (["count_rows"], {"rows": 3})
    path.unlink()
    assert run() == (["count_rows"], {"rows": None})


def _json(path):
    from kedro_datasets.json import JSONDataset

    return JSONDataset(filepath=str(path))
