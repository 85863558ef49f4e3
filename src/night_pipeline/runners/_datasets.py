"""How the runners see a catalog entry: parameters, in-memory data, or files to fingerprint."""

from __future__ import annotations

import logging
import os
from typing import Any

from night_pipeline.incremental.fingerprint import FileStatCache, combine, path_fingerprint, value_fingerprint

logger = logging.getLogger(__name__)

LOCAL_PROTOCOLS = {None, "", "file", "local"}

PARAMS = "params"
MEMORY = "memory"
FILES = "files"
UNKNOWN = "unknown"


def is_parameter(name: str) -> bool:
    return name == "parameters" or name.startswith("params:")


def get_dataset(catalog: Any, name: str) -> Any | None:
    """The dataset object behind ``name`` (factory patterns resolved); ``None`` when none."""
    try:
        return catalog.get(name, fallback_to_runtime_pattern=True)
    except TypeError:  # catalogs without runtime patterns
        return catalog.get(name) if name in catalog else None
    except Exception:  # noqa: BLE001
        return None


def kind_of(catalog: Any, name: str) -> str:
    """``params``, ``memory`` (not persisted: lost when the run ends), ``files`` or ``unknown``."""
    if is_parameter(name):
        return PARAMS
    dataset = get_dataset(catalog, name)
    if dataset is None or getattr(dataset, "_EPHEMERAL", False):
        return MEMORY
    if hasattr(dataset, "_list_partitions") and hasattr(dataset, "_path"):
        return FILES
    if hasattr(dataset, "_filepath"):
        return FILES
    return UNKNOWN


def files_fingerprint(dataset: Any, cache: FileStatCache) -> str | None:  # noqa: PLR0911
    """Fingerprint of a persisted dataset's files; ``None`` when it does not exist.

    Partitioned datasets: every partition (relative path and content); file datasets: the file
    (or, for datasets saved as a folder, every file below it). Non-local file systems give the
    metadata their ``info`` reports (size, modification time or ETag) instead of a hash.
    """
    if hasattr(dataset, "_list_partitions") and hasattr(dataset, "_path"):
        if hasattr(dataset, "_invalidate_caches"):
            dataset._invalidate_caches()
        protocol = getattr(dataset, "_protocol", None)
        try:
            partitions = _local_partitions(dataset) if protocol in LOCAL_PROTOCOLS else None
            partitions = dataset._list_partitions() if partitions is None else partitions
        except FileNotFoundError:
            return None
        if not partitions:
            return None
        root = str(dataset._normalized_path if hasattr(dataset, "_normalized_path") else dataset._path)
        if protocol in LOCAL_PROTOCOLS:
            fp = cache.files(partitions, root=root)
            return None if fp is None else combine(["partitions", root, fp])
        fs = dataset._filesystem
        return combine(["remote-partitions", root, *(_remote_info(fs, p) for p in sorted(partitions))])

    protocol = getattr(dataset, "_protocol", None)
    path = dataset._filepath
    if hasattr(dataset, "_get_load_path"):
        try:
            path = dataset._get_load_path()
        except Exception:  # noqa: BLE001  (a versioned dataset with no version yet)
            return None
    if protocol in LOCAL_PROTOCOLS:
        fp = path_fingerprint(str(path), cache)
        return None if fp is None else combine(["file", str(path), fp])
    fs = getattr(dataset, "_fs", None)
    if fs is None:
        return combine(["unverifiable", str(path)]) if dataset.exists() else None
    try:
        return combine(["remote", str(path), _remote_info(fs, str(path))])
    except FileNotFoundError:
        return None


def _local_partitions(dataset: Any) -> list[str] | None:
    """Kedro's ``PartitionedDataset`` listing of a local folder (every file below it that ends with
    the suffix), by ``os.walk``: fsspec's walk was most of a no-op run's planning. ``None`` for a
    dataset that lists its partitions its own way or with load arguments (Kedro's listing then)."""
    from kedro_datasets.partitions import PartitionedDataset

    inner = getattr(dataset, "wrapped", dataset)
    if type(inner)._list_partitions is not PartitionedDataset._list_partitions or inner._load_args:
        return None
    root = inner._normalized_path
    suffix = inner._filename_suffix
    paths = (os.path.join(d, f) for d, _, files in os.walk(root) for f in files)
    return [p for p in paths if p.endswith(suffix)]  # a suffix may name a folder too: "/metadata.csv"


def _remote_info(fs: Any, path: str) -> str:
    info = fs.info(path)
    keep = ("name", "size", "mtime", "LastModified", "ETag", "etag", "md5Hash", "crc32c", "last_modified")
    return combine(f"{k}={info[k]}" for k in keep if k in info)


def fingerprint(catalog: Any, name: str, cache: FileStatCache) -> tuple[str, str | None]:
    """``(kind, fingerprint)`` of a dataset as it is now (memory: no fingerprint of its own)."""
    kind = kind_of(catalog, name)
    if kind == PARAMS:
        dataset = get_dataset(catalog, name)
        try:
            value = dataset.load()
        except Exception as exc:  # noqa: BLE001  (Kedro's own message names no parameter)
            raise ValueError(
                f"parameter {name.removeprefix('params:')!r}, an input of the pipeline, is not in the "
                "configuration (conf/<env>/parameters*.yml)"
            ) from exc
        return kind, value_fingerprint(value)
    if kind == FILES:
        return kind, files_fingerprint(get_dataset(catalog, name), cache)
    if kind == UNKNOWN:
        dataset = get_dataset(catalog, name)
        try:
            exists = bool(dataset.exists())
        except Exception:  # noqa: BLE001
            exists = False
        return kind, (combine(["exists", type(dataset).__name__, name]) if exists else None)
    return kind, None
