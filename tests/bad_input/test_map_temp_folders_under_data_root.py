"""The map build's temporary folders (``night_pipeline_maps_*``) live under the project's data
folder and the next run removes those a killed build left.

The fault probe found killed map builds leaving ``night_pipeline_map_*`` folders in the system
temp folder, which no run removed (now ``night_pipeline_maps_*``: one folder of a map per feature
configuration). During a run ``RunGuardHooks`` points ``tempfile`` (and
``TMPDIR``, for worker processes) at ``<data_root>/.tmp``; the node ``build_day_maps`` builds there
and the maps' dataset renames the finished folder into place (one file system: no copy).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path
from types import SimpleNamespace

import pandas as pd
import pytest

from night_pipeline.atomic import SCRATCH
from night_pipeline.datasets.sfm_maps_dataset import SfMMapsDataset
from night_pipeline.hooks import RunGuardHooks
from night_pipeline.pipelines.mapping import nodes

FRAMES = pd.DataFrame({"frame_id": ["d0", "d1", "d2"], "traversal": ["day_1"] * 3})


class _Catalog:
    def __contains__(self, name):
        return False


def _run_guard(data: Path) -> RunGuardHooks:
    """The hooks as a run starts them on the data folder ``data``."""
    hooks = RunGuardHooks()
    hooks.after_context_created(SimpleNamespace(config_loader={"globals": {"data_root": str(data)}}))
    hooks.before_pipeline_run({}, SimpleNamespace(all_outputs=set), _Catalog())
    return hooks


def _stub_build(frames, root, camera, out, *args, name, **build):
    """build_maps' part that matters here: it fills ``out`` and says what it built."""
    (Path(out) / "sift").mkdir()
    (Path(out) / "map.json").write_text(json.dumps({"maps": ["sift"], "name": name, "frames": len(frames)}))
    return {"sift": {"frames": len(frames)}}


def _build_day_maps(monkeypatch):
    monkeypatch.setattr(nodes, "build_maps", _stub_build)
    monkeypatch.setattr(nodes, "map_cameras", lambda frames, cameras, traversal: {})
    monkeypatch.setattr(nodes, "require", lambda plan, stage: None)
    params = {"traversal": "day_1", "raw_root": "raw", "features": ["sift"], "build": {}}
    # the stage plan's mapping gate: maps from the known poses (build_maps, stubbed above)
    plan = {"mapping": {"method": "triangulation"}}
    return nodes.build_day_maps(FRAMES, {}, plan, params)


def _system_maps() -> set[str]:
    return {p.name for p in Path(tempfile.gettempdir()).glob("night_pipeline_map*")}


def test_the_map_is_built_under_the_data_folder_and_renamed_into_place(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", None)
    system_before = _system_maps()
    data = tmp_path / "data"
    hooks = _run_guard(data)
    try:
        maps, report = _build_day_maps(monkeypatch)
        built = Path(maps.path)
        assert built.parent == (data / SCRATCH).resolve() and built.name.startswith("night_pipeline_maps_")
        assert report == {"traversal": "day_1", "frames": 3, "maps": {"sift": {"frames": 3}}}
        inode = (built / "map.json").stat().st_ino
        SfMMapsDataset(str(data / "06_models" / "day_maps")).save(maps)
    finally:
        hooks.after_pipeline_run()
    final = data / "06_models" / "day_maps" / "map.json"
    assert json.loads(final.read_text()) == {"maps": ["sift"], "name": "day_1", "frames": 3}
    assert final.stat().st_ino == inode, "renamed into place, not copied"
    assert not list(data.rglob("night_pipeline_map*"))
    assert _system_maps() == system_before, "nothing in the system temp folder"


KILLED_BUILD = r"""
import os, signal, sys, tempfile
from pathlib import Path
from types import SimpleNamespace
from night_pipeline.hooks import RunGuardHooks

hooks = RunGuardHooks()
hooks.after_context_created(SimpleNamespace(config_loader={"globals": {"data_root": sys.argv[1]}}))
catalog = type("Catalog", (), {"__contains__": lambda self, name: False})()
hooks.before_pipeline_run({}, SimpleNamespace(all_outputs=set), catalog)
out = Path(tempfile.mkdtemp(prefix="night_pipeline_maps_"))  # as build_day_maps makes its folder
(out / "features").mkdir()
(out / "features" / "000000.npz").write_bytes(b"half a map")
print(out, flush=True)
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_a_killed_builds_folder_is_removed_by_the_next_run(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", None)
    data = tmp_path / "data"
    system = {**os.environ, "TMPDIR": str(tmp_path / "system")}  # where the build went before
    killed = subprocess.run([sys.executable, "-c", KILLED_BUILD, str(data)], capture_output=True, text=True,
                            timeout=120, check=False, env=system)  # fmt: skip
    assert killed.returncode == -signal.SIGKILL, killed.stderr[-2000:]
    left = Path(killed.stdout.strip())
    assert left.parent == (data / SCRATCH).resolve() and (left / "features" / "000000.npz").is_file()
    assert not (tmp_path / "system").exists(), "the build never used the system temp folder"
    hooks = _run_guard(data)  # the next run
    try:
        assert not left.exists() and list((data / SCRATCH).iterdir()) == []
    finally:
        hooks.after_pipeline_run()


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_worker_processes_of_a_run_make_their_temporary_folders_under_the_data_folder(tmp_path, method):
    import multiprocessing

    data = tmp_path / "data"
    hooks = _run_guard(data)
    try:
        with multiprocessing.get_context(method).Pool(1) as pool:
            folder = pool.apply(tempfile.mkdtemp, (), {"prefix": "night_pipeline_maps_"})
    finally:
        hooks.after_pipeline_run()
    assert Path(folder).parent == (data / SCRATCH).resolve()
