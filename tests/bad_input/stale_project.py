"""A small project for the stale-input cases: a raw layout written to disk, the project's own
catalog entries and conf/base parameters (``globals`` pointed at a temporary folder), and the
project's nodes run by the ``IncrementalRunner`` as ``kedro run`` would run them."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from kedro.config import OmegaConfigLoader
from kedro.framework.hooks import hook_impl
from kedro.framework.hooks.manager import _create_hook_manager
from kedro.io import DataCatalog, MemoryDataset
from kedro.pipeline import Pipeline
from tests.support import pinhole_cameras, raw_layout

from night_pipeline.runners import IncrementalRunner

PROJECT = Path(__file__).resolve().parents[2]


class StaleProject:
    """``root/raw`` (a raw layout of two traversals, ``n`` frames each, ``cameras.json`` and the
    tables on disk), ``root/data`` (the outputs and the manifest) and ``root/conf/base`` (the
    project's conf/base with its globals pointed there)."""

    def __init__(self, root: Path, n: int = 6):
        self.root = root
        self.raw = root / "raw"
        self.data = root / "data"
        traversals, tables = raw_layout(self.raw, n=n)
        traversals.to_csv(self.raw / "traversals.csv", index=False)
        for name, table in tables.items():
            table.to_csv(self.raw / name / "metadata.csv", index=False)
        (self.raw / "cameras.json").write_text(json.dumps(pinhole_cameras({"cam0": (32, 24)})))
        conf = root / "conf" / "base"
        shutil.copytree(PROJECT / "conf" / "base", conf)
        (conf / "globals.yml").write_text(f"data_root: {self.data}\nraw_root: {self.raw}\n")
        self.overrides: dict[str, dict] = {}
        self.ran: list[str] = []

    def _config(self) -> tuple[dict, dict]:
        conf = self.root / "conf"
        loader = OmegaConfigLoader(conf_source=str(conf), env="base", base_env="base", default_run_env="base")
        return loader["catalog"], loader["parameters"]

    def catalog(self, pipeline: Pipeline) -> DataCatalog:
        entries, parameters = self._config()
        names = pipeline.datasets()
        catalog = DataCatalog.from_config({k: v for k, v in entries.items() if k in names})
        for name in names:
            if name.startswith("params:"):
                value = parameters
                for key in name.removeprefix("params:").split("."):
                    value = value[key]
                top = name.removeprefix("params:")
                value = {**value, **self.overrides.get(top, {})} if isinstance(value, dict) else value
                catalog[name] = MemoryDataset(value, copy_mode="deepcopy")
        return catalog

    def run(self, pipeline: Pipeline, catalog: DataCatalog | None = None) -> IncrementalRunner:
        """``pipeline`` run incrementally (the manifest under ``data``); ``self.ran``: the nodes run."""
        runner = IncrementalRunner(
            manifest_path=self.data / ".incremental" / "manifest.json", packages=("night_pipeline", "tests")
        )
        self.ran = ran = []

        class Spy:
            @hook_impl
            def before_node_run(self, node):
                ran.append(node.name)

        manager = _create_hook_manager()
        manager.register(Spy())
        runner.run(pipeline, catalog if catalog is not None else self.catalog(pipeline), hook_manager=manager)
        return runner


def bump_mtime(path: Path) -> None:
    """A file edited within the file system's time resolution: its mtime moved on, as an editor's."""
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 2_000_000_000))
