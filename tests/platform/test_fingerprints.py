"""Domain-level fingerprints (no Kedro): values, files and folders."""

from __future__ import annotations

import os

import numpy as np

from night_pipeline.incremental import FileStatCache, path_fingerprint, value_fingerprint


def test_parameter_values_ignore_key_order_but_not_types():
    assert value_fingerprint({"a": 1, "b": [1, 2]}) == value_fingerprint({"b": [1, 2], "a": 1})
    assert value_fingerprint({"a": 1}) != value_fingerprint({"a": 1.0})
    assert value_fingerprint({"a": 0.1}) != value_fingerprint({"a": 0.1 + 1e-16 * 2})
    assert value_fingerprint(np.float64(2.5)) == value_fingerprint(2.5)
    assert value_fingerprint(object) == value_fingerprint(object)  # pickled fallback is stable


def test_unchanged_files_are_not_hashed_again(tmp_path):
    f = tmp_path / "a.bin"
    f.write_bytes(b"x" * 1000)
    cache = FileStatCache()
    first = cache.file(f)
    assert cache.file(f) == first and cache.hashed == 1
    st = f.stat()
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))  # touched, same bytes
    assert cache.file(f) == first and cache.hashed == 2
    f.write_bytes(b"y" * 1000)
    assert cache.file(f) != first
    assert cache.file(tmp_path / "missing") is None


def test_a_folder_fingerprint_sees_added_and_removed_files(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "1.txt").write_text("1")
    cache = FileStatCache()
    one = path_fingerprint(tmp_path / "d", cache)
    (tmp_path / "d" / "2.txt").write_text("2")
    two = path_fingerprint(tmp_path / "d", cache)
    (tmp_path / "d" / "2.txt").unlink()
    assert one != two and path_fingerprint(tmp_path / "d", cache) == one
    assert path_fingerprint(tmp_path / "nothing", cache) is None


def test_the_fast_partition_listing_is_kedros_own(tmp_path):
    """The runner lists a local partitioned folder with os.walk instead of fsspec (the cost of a
    no-op run): the same files as Kedro's listing, whatever the suffix names."""
    from kedro_datasets.partitions import PartitionedDataset

    from night_pipeline.datasets.optional_dataset import OptionalDataset
    from night_pipeline.runners._datasets import _local_partitions

    for rel in ("day_1/metadata.csv", "day_1/other.csv", "night_1/metadata.csv", "deep/er/x.json",
                "y.json", ".hidden/z.json", "night_1/metadata.csv.bak"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("1")
    for suffix in ("/metadata.csv", ".json", ""):
        dataset = PartitionedDataset(path=str(tmp_path), dataset="json.JSONDataset", filename_suffix=suffix)
        assert sorted(_local_partitions(dataset)) == sorted(dataset._list_partitions()), suffix
    wrapped = OptionalDataset({"type": "partitions.PartitionedDataset", "path": str(tmp_path),
                               "dataset": "json.JSONDataset", "filename_suffix": ".json"})
    assert len(_local_partitions(wrapped)) == 3
    with_args = PartitionedDataset(path=str(tmp_path), dataset="json.JSONDataset", load_args={"maxdepth": 1})
    assert _local_partitions(with_args) is None  # Kedro's own listing then
