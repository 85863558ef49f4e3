"""A disk that fills up while an output is written: the previous run's output stays byte for
byte, the error names the dataset and the path, and no temporary is left.

The fault probe saw ``ingestion_report.json`` become 28,672 bytes of invalid JSON and
``frame_index.parquet`` already replaced, because Kedro's datasets wrote their target in place.
The catalog here is made the way a run makes it (``RunGuardHooks`` →
``make_catalog_saves_atomic``), one dataset of each type the project's catalog saves; the disk
fills after 100 bytes of the new file (a patched writer), and once on a real 64 KiB tmpfs.
"""

from __future__ import annotations

import errno
import json
import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path
from unittest import mock

import matplotlib
import numpy as np
import pandas as pd
import pytest
from kedro.io import DataCatalog
from kedro.io.core import DatasetError

from night_pipeline.atomic import TEMPORARY_NAME, AtomicFile, write_bytes
from night_pipeline.hooks import make_catalog_saves_atomic

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _figure(n: int):
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot(range(n))
    return fig


# dataset name -> (catalog entry, its target below the data folder, old value, new value)
CASES = {
    "frame_index": (
        {"type": "pandas.ParquetDataset"},
        "frame_index.parquet",
        lambda: pd.DataFrame({"frame_id": ["a", "b"]}),
        lambda: pd.DataFrame({"frame_id": [f"f{i}" for i in range(5000)]}),
    ),
    "ingestion_report": (
        {"type": "json.JSONDataset", "save_args": {"indent": 1}},
        "ingestion_report.json",
        lambda: {"frames": 2},
        lambda: {"frames": list(range(5000))},
    ),
    "matching_table": (
        {"type": "pandas.CSVDataset", "save_args": {"index": False}},
        "matching_table.csv",
        lambda: pd.DataFrame({"x": [1]}),
        lambda: pd.DataFrame({"x": range(5000)}),
    ),
    "matching_table_md": (
        {"type": "text.TextDataset"},
        "matching_table.md",
        lambda: "| old |",
        lambda: "| new |\n" * 2000,
    ),
    "synthetic_world": (
        {"type": "pickle.PickleDataset"},
        "world.pkl",
        lambda: {"old": 1},
        lambda: {"new": list(range(5000))},
    ),
    "patch_grid_figure": (
        {"type": "matplotlib.MatplotlibDataset"},
        "patch_grid.png",
        lambda: _figure(2),
        lambda: _figure(50),
    ),
    "patch_grid_png": (
        {"type": "night_pipeline.datasets.image_dataset.OpenCVImageDataset"},
        "grid.png",
        lambda: np.zeros((8, 8), np.uint8),
        lambda: np.random.default_rng(0).integers(0, 255, (64, 64), dtype=np.uint8),
    ),
}


def _catalog(data: Path) -> DataCatalog:
    config = {name: {**entry, "filepath": str(data / target)} for name, (entry, target, *_) in CASES.items()}
    config["dynamic_masks"] = {  # partitioned, overwrite: true (it removed the folder first)
        "type": "partitions.PartitionedDataset",
        "path": str(data / "dynamic_masks"),
        "dataset": "night_pipeline.datasets.image_dataset.OpenCVImageDataset",
        "filename_suffix": ".png",
        "overwrite": True,
    }
    config["pose_figures"] = {  # partitioned, overwrite: false
        "type": "partitions.PartitionedDataset",
        "path": str(data / "pose_figures"),
        "dataset": {"type": "pandas.CSVDataset", "save_args": {"index": False}},
        "filename_suffix": ".csv",
    }
    return DataCatalog.from_config(config)


class FillingDisk:
    """A file whose disk is full after ``room`` more bytes: the write that crosses it writes
    what fits, then fails as ``write(2)`` does (no file name in the error)."""

    def __init__(self, real, room: int):
        self.real, self.room = real, room

    def write(self, data):
        if len(data) > self.room:
            self.real.write(data[: self.room])
            self.real.flush()
            self.room = 0
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.room -= len(data)
        return self.real.write(data)

    def __getattr__(self, name):
        return getattr(self.real, name)

    def __enter__(self):  # a writer of its own may open it in a `with` block
        return self

    def __exit__(self, *exc):
        return self.real.__exit__(*exc)


def _disk_full_after(room: int):
    real_fdopen = os.fdopen
    return mock.patch(
        "night_pipeline.atomic.os.fdopen", lambda fd, *a, **k: FillingDisk(real_fdopen(fd, *a, **k), room)
    )


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture
def saved(tmp_path):
    """The data folder after a good run, its catalog made atomic as a run makes it."""
    data = tmp_path / "data"
    catalog = _catalog(data)
    for name, (_, _, old, _) in CASES.items():
        catalog.save(name, old())
    catalog.save("dynamic_masks", {"f1": np.full((4, 4), 1, np.uint8), "f2": np.full((4, 4), 2, np.uint8)})
    catalog.save("pose_figures", {"a": pd.DataFrame({"v": [1]}), "b": pd.DataFrame({"v": [2]})})
    assert make_catalog_saves_atomic(catalog, set(catalog.keys())) == []
    return data, catalog


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_full_disk_keeps_the_previous_file_and_names_dataset_and_path(saved, name):
    data, catalog = saved
    before = _files(data)
    target = data / CASES[name][1]
    with _disk_full_after(100), pytest.raises(DatasetError) as err:
        catalog.save(name, CASES[name][3]())
    message = str(err.value)
    assert message.startswith(f"{name}:"), message
    assert f"[Errno 28] No space left on device: '{target}'" in message, message
    assert _files(data) == before, "the previous outputs are intact, byte for byte, and no temporary is left"


def test_a_full_disk_while_replacing_a_partitioned_folder_keeps_every_old_partition(saved):
    """``overwrite: true`` used to remove the folder before writing: a failure half-way left
    some new partitions and none of the old ones."""
    data, catalog = saved
    before = _files(data)
    new = {f"g{i}": np.random.default_rng(i).integers(0, 255, (32, 32), dtype=np.uint8) for i in range(4)}
    with _disk_full_after(100), pytest.raises(DatasetError, match=r"^dynamic_masks:(?s:.*)No space left"):
        catalog.save("dynamic_masks", new)
    assert _files(data) == before
    catalog.save("dynamic_masks", new)  # with room, the new folder replaces the old one whole
    assert sorted(p.name for p in (data / "dynamic_masks").iterdir()) == [f"g{i}.png" for i in range(4)]


def test_a_partition_that_fails_to_compute_keeps_the_old_folder(saved):
    data, catalog = saved
    before = _files(data)

    def boom():
        raise RuntimeError("mask of f9 failed")

    with pytest.raises(DatasetError, match="mask of f9 failed"):
        catalog.save("dynamic_masks", {"f0": np.zeros((4, 4), np.uint8), "f9": boom})
    assert _files(data) == before


def test_a_full_disk_in_a_kept_partition_folder_keeps_that_partition(saved):
    data, catalog = saved
    before = _files(data)
    with _disk_full_after(10), pytest.raises(DatasetError, match=r"^pose_figures:(?s:.*)No space left"):
        catalog.save("pose_figures", {"a": pd.DataFrame({"v": range(1000)})})
    assert _files(data) == before


def test_the_project_writers_name_the_path_on_a_full_disk(tmp_path):
    """``write_bytes`` and ``AtomicFile`` (the manifest's and the run timings' writes) never end
    in a bare ``OSError: [Errno 28]``."""
    target = tmp_path / ".incremental" / "manifest.json"
    target.parent.mkdir()
    target.write_text('{"version": 1}')
    with _disk_full_after(5), pytest.raises(OSError) as err:
        with AtomicFile(target, "w", fsync=True) as fh:
            json.dump({"nodes": list(range(1000))}, fh)
    assert err.value.errno == errno.ENOSPC and err.value.filename == str(target)
    assert str(err.value) == f"[Errno 28] No space left on device: '{target}'"
    with _disk_full_after(5), pytest.raises(OSError, match=r"No space left on device: '.*frame\.png'"):
        write_bytes(tmp_path / "frame.png", b"x" * 100)
    assert _files(tmp_path) == {".incremental/manifest.json": b'{"version": 1}'}


def test_the_manifest_save_names_its_path_and_keeps_the_last_manifest(tmp_path):
    """The probe's full disk ended in a bare ``OSError: [Errno 28]`` from the manifest save."""
    from night_pipeline.hooks import write_timings
    from night_pipeline.incremental.manifest import Manifest

    path = tmp_path / "data" / ".incremental" / "manifest.json"
    manifest = Manifest(path)
    manifest.record("clean", {"inputs": {}})
    before = path.read_bytes()
    with _disk_full_after(50), pytest.raises(OSError) as err:
        manifest.record("featurise", {"inputs": {f"x{i}": i for i in range(1000)}})
    assert str(err.value) == f"[Errno 28] No space left on device: '{path}'"
    timings = tmp_path / "data" / "08_reporting" / "run_timings.csv"
    with _disk_full_after(5), pytest.raises(OSError, match=rf"No space left on device: '{timings}'"):
        write_timings(timings, [{"node": "clean", "status": "run"}])
    assert _files(tmp_path) == {"data/.incremental/manifest.json": before}


def test_a_failing_rename_keeps_the_previous_file(saved):
    data, catalog = saved
    before = _files(data)
    with (
        mock.patch("night_pipeline.atomic.os.replace", side_effect=OSError(errno.EXDEV, "cross-device")),
        pytest.raises(DatasetError, match=r"^ingestion_report:"),
    ):
        catalog.save("ingestion_report", {"frames": 3})
    assert _files(data) == before


TMPFS_DRIVER = r"""
import json, sys
from pathlib import Path
import pandas as pd
from kedro.io import DataCatalog
from night_pipeline.hooks import make_catalog_saves_atomic

disk = Path(sys.argv[1])
catalog = DataCatalog.from_config({
    "frame_index": {"type": "pandas.ParquetDataset", "filepath": str(disk / "frame_index.parquet")},
    "ingestion_report": {"type": "json.JSONDataset", "filepath": str(disk / "ingestion_report.json")},
})
make_catalog_saves_atomic(catalog, {"frame_index", "ingestion_report"})
catalog.save("frame_index", pd.DataFrame({"frame_id": ["a", "b"]}))
catalog.save("ingestion_report", {"frames": 2})
before = {p.name: p.read_bytes().hex() for p in disk.iterdir()}
errors = {}
big = pd.DataFrame({"frame_id": [f"frame_{i:07d}" for i in range(40000)]})
for name, value in (("frame_index", big), ("ingestion_report", {"frames": list(range(40000))})):
    try:
        catalog.save(name, value)
    except Exception as exc:
        errors[name] = str(exc)
after = {p.name: p.read_bytes().hex() for p in disk.iterdir()}
print(json.dumps({"errors": errors, "intact": before == after, "names": sorted(after)}))
"""


def test_on_a_real_full_tmpfs(tmp_path):
    """The same on a 64 KiB tmpfs, mounted in a user and mount namespace of its own."""
    if (
        shutil.which("unshare") is None
        or subprocess.run(["unshare", "-rm", "true"], capture_output=True, check=False).returncode != 0
    ):
        pytest.skip("no unprivileged mount namespace here (unshare -rm) to mount a tmpfs in")
    disk = tmp_path / "disk"
    disk.mkdir()
    driver = tmp_path / "driver.py"
    driver.write_text(TMPFS_DRIVER)
    script = f'mount -t tmpfs -o size=64k tmpfs "{disk}" && exec "{sys.executable}" "{driver}" "{disk}"'
    done = subprocess.run(
        ["unshare", "-rm", "sh", "-c", script],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        env={**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"},
    )
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert result["intact"] and result["names"] == ["frame_index.parquet", "ingestion_report.json"]
    for name in ("frame_index", "ingestion_report"):
        target = next(n for n in result["names"] if n.startswith(name))
        assert result["errors"][name].startswith(f"{name}:")
        assert f"[Errno 28] No space left on device: '{disk / target}'" in result["errors"][name]
    assert not any(TEMPORARY_NAME.match(n) for n in result["names"])


def test_atomic_datasets_travel_to_worker_processes(saved):
    """The incremental runner's pool pickles the whole catalog with a node, the Dask runner the
    datasets it sends."""
    from night_pipeline.datasets.atomic_saves import (
        AtomicLocalFileSystem,
        AtomicPartitions,
        SwappingPartitionedDataset,
    )

    _, catalog = saved
    table = pickle.loads(pickle.dumps(catalog.get("frame_index")))
    assert type(table._fs) is AtomicLocalFileSystem
    masks = pickle.loads(pickle.dumps(catalog.get("dynamic_masks")))
    assert type(masks) is SwappingPartitionedDataset and isinstance(masks._dataset_type, AtomicPartitions)
    sent = pickle.loads(pickle.dumps(catalog))  # runners/_worker.run_pickled_node's payload
    assert type(sent.get("ingestion_report")._fs) is AtomicLocalFileSystem
    assert type(sent.get("dynamic_masks")) is SwappingPartitionedDataset
