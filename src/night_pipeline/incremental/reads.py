"""Files a node reads beside the catalog, so that the incremental runner fingerprints them too.

The catalog's datasets are fingerprinted by the runner; some files are named elsewhere — by a
parameter (a label file in ``annotation.sources``, a checkpoint at ``pretrained_weights``) or by
a row of the data (a frame outside ``raw_root``, allowed with ``allow_outside_root``). The code
that opens such a file declares it (:func:`declare`, or :func:`declare_glob` for a pattern, so
that a file newly matching it counts too); the runner collects what the node running in this
process declared (:func:`collecting`), keeps each entry's fingerprint in the node's record, and
runs the node again when one changed: size and modification time, then the content hash, as for
the catalog's files. Declaring costs nothing without a runner collecting (a notebook, Kedro's
``SequentialRunner``). Declare in the node's own process: a pool the node starts does not report.
"""

from __future__ import annotations

import glob
import os
from collections.abc import Iterator
from contextlib import contextmanager

from night_pipeline.incremental.fingerprint import FileStatCache, combine, path_fingerprint

GLOB = "glob:"

_collecting: list[set[str]] = []  # one set per node being run in this process (the innermost last)


def declare(*paths: str | os.PathLike) -> None:
    """The node running now reads these files (or every file below these folders)."""
    if _collecting:
        _collecting[-1].update(os.path.abspath(p) for p in paths)


def declare_glob(pattern: str | os.PathLike) -> None:
    """The node running now reads every file matching ``pattern`` (``glob``, ``**`` recursive)."""
    if _collecting:
        _collecting[-1].add(GLOB + os.path.abspath(pattern))


@contextmanager
def collecting() -> Iterator[set[str]]:
    """What the code run inside declares: absolute paths, and patterns prefixed ``glob:``."""
    entries: set[str] = set()
    _collecting.append(entries)
    try:
        yield entries
    finally:
        _collecting.remove(entries)


def fingerprint(entry: str, cache: FileStatCache) -> str | None:
    """An entry as it is now: a file's or folder's fingerprint (``None`` when absent), or a
    pattern's matches, names and contents."""
    if entry.startswith(GLOB):
        matches = sorted(glob.glob(entry.removeprefix(GLOB), recursive=True))
        return combine(["glob", *(f"{m}={path_fingerprint(m, cache)}" for m in matches)])
    return path_fingerprint(entry, cache)


def describe(entry: str) -> str:
    """An entry in a log line."""
    if entry.startswith(GLOB):
        return f"the files matching '{entry.removeprefix(GLOB)}'"
    return f"file '{entry}'"
