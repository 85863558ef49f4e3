"""Per-frame work in chunks: in this process, on a process pool, and shared by a Dask cluster's
workers when a node runs inside a Dask task (the DaskRunner case)."""

from __future__ import annotations

import io
import json
import os
import pickle
import sys
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from kedro.io import DataCatalog
from kedro.pipeline import Node, Pipeline

from night_pipeline.parallel import in_dask_task, ordered_map
from night_pipeline.pipelines.ingestion.nodes import inspect_listed_frames
from night_pipeline.runners.dask_runner import DaskRunner

HERE = str(Path(__file__).parent)
sys.path.insert(0, HERE)
import dask_nodes  # noqa: E402

sys.path.remove(HERE)


@pytest.fixture
def rendezvous(tmp_path, monkeypatch):
    """Every task waits until a second worker process has one too (``dask_nodes``)."""
    folder = tmp_path / "rendezvous"
    folder.mkdir()
    monkeypatch.setenv(dask_nodes.RENDEZVOUS, str(folder))
    return folder


@pytest.fixture
def cluster(monkeypatch, rendezvous):
    from distributed import Client, LocalCluster

    monkeypatch.syspath_prepend(HERE)  # spawned workers import the test's functions from here
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as lc, \
            Client(lc) as client:
        yield client


@pytest.mark.parametrize("workers", [1, 2])
def test_results_keep_input_order_and_every_item_ticks(workers, tmp_path, monkeypatch):
    if workers == 2:  # both pool processes must take chunks (see dask_nodes)
        (tmp_path / "rendezvous").mkdir()
        monkeypatch.setenv(dask_nodes.RENDEZVOUS, str(tmp_path / "rendezvous"))
    bar = io.StringIO()
    out = list(ordered_map(dask_nodes.square_with_pid, range(13), workers=workers, chunksize=3,
                           progress={"total": 13, "file": bar, "mininterval": 0, "ascii": True}))
    assert [v for v, _ in out] == [i * i for i in range(13)]
    assert "13/13" in bar.getvalue()  # the bar advanced once per item
    pids = {pid for _, pid in out}
    assert (pids == {os.getpid()}) if workers == 1 else (os.getpid() not in pids and len(pids) == 2)
    assert not in_dask_task()


def test_pool_processes_run_opencv_on_one_thread_each():
    # two processes with a thread per core each would oversubscribe the cores the pool already uses
    before = cv2.getNumThreads()
    assert set(ordered_map(dask_nodes.opencv_threads, range(4), workers=2, chunksize=1)) == {1}
    assert cv2.getNumThreads() == before  # this process gets its threads back


def test_a_bad_chunksize_is_refused():
    with pytest.raises(ValueError, match="chunksize must be >= 1, got 0"):
        list(ordered_map(abs, [1], chunksize=0))


def test_inside_a_dask_task_the_chunks_are_shared_by_both_workers(cluster):
    worker_pids = set(cluster.run(os.getpid).values())
    out = cluster.submit(dask_nodes.ordered_map_in_a_task, 40, 2, pure=False).result()
    assert [v for v, _ in out] == [i * i for i in range(40)]
    assert {pid for _, pid in out} == worker_pids and len(worker_pids) == 2


def test_the_ingestion_node_on_the_dask_runner_splits_its_frames_over_both_workers(tmp_path, cluster):
    from distributed import get_task_stream

    rng = np.random.default_rng(0)
    rel = []
    for i in range(24):
        cv2.imwrite(str(tmp_path / f"f{i:02d}.png"), rng.integers(0, 255, (48, 64), np.uint8))
        rel.append(f"f{i:02d}.png")
    (tmp_path / "f05.png").write_bytes(b"")  # a broken frame keeps its place in the order
    frames = pd.DataFrame({"traversal": "t", "frame_id": [r[:-4] for r in rel], "path": rel})
    listing = {"format": "raw", "root": str(tmp_path), "frames": frames, "rejected": [], "splits": {}}
    params = {"raw_root": str(tmp_path), "workers": 1, "chunksize": 2}
    (tmp_path / "listing.pkl").write_bytes(pickle.dumps(listing))
    catalog = DataCatalog.from_config({
        "listing": {"type": "pickle.PickleDataset", "filepath": str(tmp_path / "listing.pkl")},
        "inspection": {"type": "pickle.PickleDataset", "filepath": str(tmp_path / "inspection.pkl")},
        "params": {"type": "json.JSONDataset", "filepath": str(tmp_path / "params.json")},
    })
    (tmp_path / "params.json").write_text(json.dumps(params))
    pipeline = Pipeline([Node(inspect_listed_frames, ["listing", "params"], "inspection", name="inspect")])
    with get_task_stream(cluster) as stream:
        DaskRunner(address=cluster.scheduler_info()["address"]).run(pipeline, catalog)
    dask_result = pickle.loads((tmp_path / "inspection.pkl").read_bytes())
    local_result = inspect_listed_frames(listing, params)
    pd.testing.assert_frame_equal(dask_result["frames"], local_result["frames"])
    assert [r["frame_id"] for r in dask_result["rejected"]] == ["f05"]
    chunk_workers = {t["worker"] for t in stream.data if str(t["key"]).startswith("_apply")}
    assert len(chunk_workers) == 2, stream.data


def test_a_process_pool_reads_only_the_chunks_in_flight():
    consumed = []

    def items():
        for i in range(100):
            consumed.append(i)
            yield i

    out = ordered_map(dask_nodes.square_with_pid, items(), workers=2, chunksize=2)
    first = next(out)
    # four chunks (twice the workers) of two sent, the rest not read yet
    assert first[0] == 0 and len(consumed) <= 4 * 2
    assert [v for v, _ in [first, *out]] == [i * i for i in range(100)]
