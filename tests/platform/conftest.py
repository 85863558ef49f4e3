"""Fixtures of the platform tests: a tiny pipeline in its own package, and a copy of the project."""

from __future__ import annotations

import importlib
import json
import os
import shutil
import sys
import textwrap
import uuid
from pathlib import Path

import pytest
from kedro.io import DataCatalog, MemoryDataset
from kedro.pipeline import Node, Pipeline

PROJECT_ROOT = Path(__file__).resolve().parents[2]

TINY_NODES = '''
"""A tiny pipeline for the incremental runner's tests."""

SCALE = 2


def _double(values):
    return [v * SCALE for v in values]


def clean(raw, params):
    return {"values": [v + params["offset"] for v in raw["values"]]}


def featurise(cleaned):
    return {"features": _double(cleaned["values"])}


def split(features, params):
    out = {}
    for i, v in enumerate(features["features"]):
        if params.get("explode_at") == i:
            def boom():
                raise RuntimeError("crash while saving a partition")
            out[f"part_{i}"] = boom
        else:
            out[f"part_{i}"] = {"value": v * params["factor"]}
    return out


def report(parts):
    return {"total": sum(load()["value"] for load in parts.values())}


def side(raw, params):
    return {"n": len(raw["values"]), "factor": params["factor"]}
'''


class Tiny:
    """A tiny project: a package on ``sys.path``, its data folder, a catalog and a pipeline.

    raw (json) -> clean [params:a] -> cleaned (memory) -> featurise -> features (json)
      -> split [params:b] -> parts (partitioned json) -> report -> report (json)
    raw -> side [params:b] -> side (json)
    """

    def __init__(self, root: Path):
        self.root = root
        self.package = f"tiny_{uuid.uuid4().hex[:8]}"
        self.pkg_dir = root / "src" / self.package
        self.pkg_dir.mkdir(parents=True)
        (self.pkg_dir / "__init__.py").write_text("")
        self.nodes_file = self.pkg_dir / "nodes.py"
        self.source = TINY_NODES
        self.write_nodes(TINY_NODES)
        sys.path.insert(0, str(root / "src"))
        self.data = root / "data"
        self.data.mkdir()
        (self.data / "raw.json").write_text(json.dumps({"values": [1, 2, 3]}))
        self.params = {"a": {"offset": 1}, "b": {"factor": 3}}
        self.manifest = self.data / ".incremental" / "manifest.json"

    def write_nodes(self, text: str) -> None:
        before = self.nodes_file.stat().st_mtime_ns if self.nodes_file.exists() else 0
        self.nodes_file.write_text(textwrap.dedent(text))
        after = self.nodes_file.stat().st_mtime_ns
        if after <= before:  # make sure the edit is visible to stat-based caches
            os.utime(self.nodes_file, ns=(before + 1_000_000, before + 1_000_000))
        importlib.invalidate_caches()

    def module(self):
        name = f"{self.package}.nodes"
        if name in sys.modules:
            return importlib.reload(sys.modules[name])
        return importlib.import_module(name)

    def pipeline(self) -> Pipeline:
        m = self.module()
        return Pipeline([
            Node(m.clean, ["raw", "params:a"], "cleaned", name="clean"),
            Node(m.featurise, "cleaned", "features", name="featurise"),
            Node(m.split, ["features", "params:b"], "parts", name="split"),
            Node(m.report, "parts", "report", name="report"),
            Node(m.side, ["raw", "params:b"], "side", name="side"),
        ])

    def catalog(self) -> DataCatalog:
        d = str(self.data)
        catalog = DataCatalog.from_config({
            "raw": {"type": "json.JSONDataset", "filepath": f"{d}/raw.json"},
            "features": {"type": "json.JSONDataset", "filepath": f"{d}/features.json"},
            "parts": {"type": "partitions.PartitionedDataset", "path": f"{d}/parts",
                      "dataset": "json.JSONDataset", "filename_suffix": ".json"},
            "report": {"type": "json.JSONDataset", "filepath": f"{d}/report.json"},
            "side": {"type": "json.JSONDataset", "filepath": f"{d}/side.json"},
        })
        for key, value in self.params.items():
            catalog[f"params:{key}"] = MemoryDataset(value)
        catalog["cleaned"] = MemoryDataset()
        return catalog

    def run(self, force: bool = False, workers: int = 1) -> list[str]:
        """Run the pipeline incrementally; the names of the nodes that ran, in order (with
        ``workers > 1``: those run here, then those run in worker processes)."""
        from night_pipeline.runners import IncrementalRunner

        runner = IncrementalRunner(force=force, manifest_path=self.manifest, packages=(self.package,),
                                   workers=workers)
        ran: list[str] = []
        self.remote_reports: list[dict] = []
        self.remote_starts: list[str] = []

        class Spy:
            from kedro.framework.hooks import hook_impl

            @hook_impl
            def before_node_run(self, node):
                ran.append(node.name)

            def record_remote_node(self, report):
                ran.append(report["node"])
                tiny.remote_reports.append(report)

            def record_remote_start(self, report):
                tiny.remote_starts.append(report["node"])

        tiny = self

        from kedro.framework.hooks.manager import _create_hook_manager

        manager = _create_hook_manager()
        manager.register(Spy())
        runner.run(self.pipeline(), self.catalog(), hook_manager=manager)
        self.last_plan = runner.last_plan
        return ran


@pytest.fixture
def tiny(tmp_path):
    project = Tiny(tmp_path)
    yield project
    sys.path.remove(str(tmp_path / "src"))
    for name in [m for m in sys.modules if m.startswith(project.package)]:
        del sys.modules[name]


def copy_project(dest: Path) -> Path:
    """The project's pyproject.toml and conf/ in ``dest`` (the package is the installed one)."""
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy(PROJECT_ROOT / "pyproject.toml", dest)
    if (PROJECT_ROOT / ".telemetry").exists():
        shutil.copy(PROJECT_ROOT / ".telemetry", dest)
    shutil.copytree(PROJECT_ROOT / "conf", dest / "conf", ignore=shutil.ignore_patterns("local"))
    (dest / "conf" / "local").mkdir(exist_ok=True)
    (dest / "src").mkdir(exist_ok=True)
    return dest


@pytest.fixture(scope="session")
def project_copier():
    """``copy_project`` as a fixture (test modules cannot import conftest)."""
    return copy_project


def load_project_catalog(dest: Path, env: str):
    """The catalog (parameters included) of a copy of the project in ``dest`` for ``env``."""
    import os

    from kedro.framework.session import KedroSession
    from kedro.framework.startup import bootstrap_project

    project = copy_project(dest)
    bootstrap_project(project)
    cwd = os.getcwd()
    os.chdir(project)
    try:
        with KedroSession.create(project_path=project, env=env) as session:
            return session.load_context().catalog
    finally:
        os.chdir(cwd)


@pytest.fixture(scope="session")
def project_catalog():
    """``load_project_catalog`` as a fixture."""
    return load_project_catalog
