"""Atomic saves for the catalog's datasets, whatever their type: nothing half-written.

Kedro's file datasets (parquet, JSON, CSV, text, pickle, matplotlib) and the project's own
write through an fsspec file system (``dataset._fs.open(path, "wb")``) straight onto their
target, so a full disk or a failing writer left half a file where the previous run's good one
was. :func:`make_saves_atomic` gives a dataset :class:`AtomicLocalFileSystem` instead, whose
``open`` for writing returns a :class:`night_pipeline.atomic.AtomicFile`: the data goes to a
hidden temporary beside the target and is renamed onto it when the dataset's ``with`` block
ends, and removed when it raises. A ``partitions.PartitionedDataset`` gets it for every
partition; with ``overwrite: true`` (which removed the whole folder before writing the new
partitions) it builds the new folder beside the old one and swaps it in
(:class:`SwappingPartitionedDataset`). Datasets of folders that swap their folder in themselves
(``SfMMapDataset``, ``TranslatorsDataset``) say so with ``saves_atomically = True``.

The hook ``night_pipeline.hooks.RunGuardHooks`` applies it to every dataset a run saves.
Remote file systems are left as they are: an object store publishes an object only once its
upload is complete.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import fsspec
from fsspec.implementations.local import LocalFileSystem
from kedro_datasets.partitions import PartitionedDataset

from night_pipeline.atomic import AtomicFile, saving_folder, swap_in

LOCAL_PROTOCOLS = (None, "", "file", "local")


class AtomicLocalFileSystem(LocalFileSystem):
    """fsspec's local file system whose ``open(path, "w")``/``"wb"`` writes the whole file
    under a temporary name and renames it into place (:class:`~night_pipeline.atomic.AtomicFile`)."""

    def open(
        self,
        path: str,
        mode: str = "rb",
        block_size: Any = None,
        cache_options: Any = None,
        compression: Any = None,
        **kwargs: Any,
    ) -> Any:
        if mode not in ("w", "wb", "wt") or compression:
            return super().open(path, mode, block_size, cache_options, compression, **kwargs)
        path = self._strip_protocol(path)
        if self.auto_mkdir:
            self.makedirs(self._parent(path), exist_ok=True)
        text = {k: kwargs[k] for k in ("encoding", "errors", "newline") if k in kwargs and "b" not in mode}
        return AtomicFile(path, mode, **text)


def filesystem(protocol: str | None, **options: Any) -> Any:
    """``fsspec.filesystem(protocol, **options)``, atomic for a local one: for datasets that build
    their own file system (the project's)."""
    if protocol in LOCAL_PROTOCOLS:
        return AtomicLocalFileSystem(**options)
    return fsspec.filesystem(protocol, **options)


class AtomicPartitions:
    """A partitioned dataset's partition type whose instances save atomically (picklable, for
    the runners that send datasets to worker processes)."""

    def __init__(self, dataset_type: type) -> None:
        self.dataset_type = dataset_type
        self.__name__ = dataset_type.__name__  # PartitionedDataset describes itself with it

    def __call__(self, **kwargs: Any) -> Any:
        dataset = self.dataset_type(**kwargs)
        make_saves_atomic(dataset)
        return dataset


class SwappingPartitionedDataset(PartitionedDataset):
    """``partitions.PartitionedDataset`` whose ``overwrite: true`` save fills a hidden folder
    beside ``path`` (``.<name>.saving``) and swaps it in, instead of removing ``path`` first:
    a save that fails half-way (a full disk, a partition whose lazy computation raises) leaves
    the previous partitions as they were."""

    def save(self, data: dict[str, Any]) -> None:
        if not self._overwrite or self._protocol not in LOCAL_PROTOCOLS:
            return super().save(data)
        final = Path(self._normalized_path)
        staging = PartitionedDataset.__new__(PartitionedDataset)
        staging.__dict__.update(self.__dict__, _path=str(saving_folder(final)), _overwrite=False)
        Path(staging._path).mkdir()
        staging._invalidate_caches()
        try:
            staging.save(data)
        except BaseException:
            staging._filesystem.rm(staging._path, recursive=True)
            raise
        swap_in(staging._path, final)
        self._invalidate_caches()
        return None


def make_saves_atomic(dataset: Any) -> bool:
    """Make ``dataset``'s saves atomic in place (an ``OptionalDataset``'s wrapped one); ``True``
    when they are (now or already), ``False`` for a dataset this cannot reach (a remote one, or
    one that writes its files in a way of its own)."""
    inner = getattr(dataset, "wrapped", dataset)  # OptionalDataset
    if isinstance(inner, PartitionedDataset):
        if not isinstance(inner._dataset_type, AtomicPartitions):
            inner._dataset_type = AtomicPartitions(inner._dataset_type)
        if type(inner) is PartitionedDataset:  # a subclass keeps its own save
            inner.__class__ = SwappingPartitionedDataset
        return inner._protocol in LOCAL_PROTOCOLS and (
            not inner._overwrite or isinstance(inner, SwappingPartitionedDataset)
        )
    if getattr(inner, "saves_atomically", False):
        return True
    fs = getattr(inner, "_fs", None)
    if type(fs) is LocalFileSystem:
        inner._fs = AtomicLocalFileSystem(**fs.storage_options)
    return isinstance(getattr(inner, "_fs", None), AtomicLocalFileSystem)
