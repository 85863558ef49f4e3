"""The temporary names the project's atomic writes use, and the removal of strays.

Every writer saves to a hidden temporary name beside its target and renames it into place,
so a reader sees the old file or the new one, never half of one. A process killed between the
two leaves the temporary behind; the next run removes it (:func:`remove_stray_temporaries`,
called by the project's hooks before a pipeline runs). Only names of these patterns are
removed, and only files: a folder being swapped in (``SfMMapDataset``) may hold the only copy
of a map and is left to its dataset.
"""

from __future__ import annotations

import logging
import os
import re
import tempfile
from pathlib import Path

logger = logging.getLogger(__name__)

# .<name>.tmp, .<name>.<pid>.tmp, .<name>.<random>.tmp, .manifest-<random>.tmp
# .<name>.tmp-<pid> (the synthetic writer's before write_bytes: what a killed older run left),
# .run_timings-<random>.csv (the timings hook)
# read once: os.umask can only be read by setting it, which would race with threads creating files
_UMASK = os.umask(0o022)
os.umask(_UMASK)

TEMPORARY_NAME = re.compile(r"^\.(.+\.tmp|.+\.tmp-\d+|run_timings-.+\.csv)$")


def remove_stray_temporaries(root: str | os.PathLike) -> list[Path]:
    """Delete every file below ``root`` whose name is one of the atomic writers' temporary
    names; returns what was removed. Call it only while no writer of this project is running."""
    removed = []
    root = Path(root)
    if not root.is_dir():
        return removed
    for folder, _, names in os.walk(root):
        for name in names:
            if TEMPORARY_NAME.match(name):
                path = Path(folder, name)
                try:
                    path.unlink()
                except FileNotFoundError:
                    continue
                removed.append(path)
    if removed:
        logger.warning("removed %d temporary file(s) a killed run left (e.g. %s)", len(removed), removed[0])
    return removed


def temporary_beside(path: str | os.PathLike, prefix: str | None = None,
                     suffix: str = ".tmp") -> tuple[int, str]:
    """``(fd, name)`` of a new hidden temporary file in ``path``'s folder (one of the names above),
    with the mode an ordinary file gets (``0666 & ~umask``, not ``mkstemp``'s ``0600``), so the
    file renamed onto ``path`` is as readable as every other output."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=prefix or f".{path.name}.", suffix=suffix, dir=path.parent)
    os.fchmod(fd, 0o666 & ~_UMASK)
    return fd, tmp


def write_bytes(path: str | os.PathLike, data: bytes, fsync: bool = True) -> None:
    """Write ``data`` to ``path`` through a temporary name beside it, then rename: a reader sees
    the old file or the new one. ``fsync=False`` for bulk files a rerun re-derives (frames,
    features), where a flush per file would cost more than a crash can."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = temporary_beside(path)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            if fsync:
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
