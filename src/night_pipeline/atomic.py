"""The temporary names the project's atomic writes use, and the removal of strays.

Every writer saves to a hidden temporary name beside its target and renames it into place,
so a reader sees the old file or the new one, never half of one; a failed write (a full disk)
leaves the old file as it was and names the path. A process killed between the two leaves the
temporary behind; the next run removes it (:func:`remove_stray_temporaries`, called by the
project's hooks before a pipeline runs, under the run lock). Folders are swapped in the same
way (:func:`swap_in`: ``.<name>.saving`` renamed onto ``<name>``, the old one parked as
``.<name>.old`` for the moment between the two renames).

A run's own temporary files and folders (``tempfile`` in any library, e.g. the map build's)
live in :data:`SCRATCH` under the data folder, which the next run empties.
"""

from __future__ import annotations

import logging
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import IO, Any

logger = logging.getLogger(__name__)

# .<name>.tmp, .<name>.<pid>.tmp, .<name>.<random>.tmp, .manifest-<random>.tmp
# .<name>.tmp-<pid> (the synthetic writer's before write_bytes: what a killed older run left),
# .run_timings-<random>.csv (the timings hook)
# read once: os.umask can only be read by setting it, which would race with threads creating files
_UMASK = os.umask(0o022)
os.umask(_UMASK)

TEMPORARY_NAME = re.compile(r"^\.(.+\.tmp|.+\.tmp-\d+|run_timings-.+\.csv)$")
# folders of swap_in: the new one being filled, and the old one between the two renames
SAVING, PARKED = ".saving", ".old"
SCRATCH = ".tmp"          # <data_root>/.tmp: the run's tempfile folder
LOCK_FILE = ".run.lock"   # night_pipeline.run_lock: a folder holding one is another data root


def remove_stray_temporaries(root: str | os.PathLike) -> list[Path]:
    """Delete what killed writers left below ``root``: every file named like a temporary above,
    every ``.<name>.saving`` folder, and the run scratch folder :data:`SCRATCH`; a parked
    ``.<name>.old`` folder whose ``<name>`` is gone is put back (the kill came between the two
    renames of :func:`swap_in`, and it is the only copy). Folders below ``root`` holding their
    own :data:`LOCK_FILE` are other data roots (``data/test`` in ``data``) and are left to their
    runs. Returns what was removed. Call it only while no writer of this project is running."""
    removed = []
    root = Path(root)
    if not root.is_dir():
        return removed
    scratch = root / SCRATCH
    if scratch.is_dir():
        shutil.rmtree(scratch, ignore_errors=True)
        removed.append(scratch)
    for folder, dirs, names in os.walk(root):
        if folder != str(root) and LOCK_FILE in names:
            dirs[:] = []
            continue
        for name in list(dirs):
            path = Path(folder, name)
            if name.startswith(".") and name.endswith(SAVING):
                shutil.rmtree(path, ignore_errors=True)
                removed.append(path)
                dirs.remove(name)
            elif name.startswith(".") and name.endswith(PARKED):
                final = path.with_name(name[1:-len(PARKED)])
                if not final.exists():
                    path.rename(final)
                    logger.warning("put %s back: a run was killed while replacing it", final)
                else:
                    shutil.rmtree(path, ignore_errors=True)
                    removed.append(path)
                dirs.remove(name)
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


def scratch_folder(root: str | os.PathLike) -> Path:
    """``<root>/.tmp``, made if missing: the folder a run's ``tempfile`` calls use."""
    path = Path(root) / SCRATCH
    path.mkdir(parents=True, exist_ok=True)
    return path


def temporary_beside(path: str | os.PathLike, prefix: str | None = None,
                     suffix: str = ".tmp") -> tuple[int, str]:
    """``(fd, name)`` of a new hidden temporary file in ``path``'s folder (one of the names above),
    with the mode an ordinary file gets (``0666 & ~umask``, not ``mkstemp``'s ``0600``), so the
    file renamed onto ``path`` is as readable as every other output."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=prefix or f".{path.name}.", suffix=suffix, dir=path.parent)
    os.fchmod(fd, 0o666 & ~_UMASK)
    return fd, tmp


def naming(error: OSError, path: str | os.PathLike) -> OSError:
    """``error`` with ``path`` as its file name when it has none (a failed ``write`` names no
    file: ``[Errno 28] No space left on device`` becomes ``...: '/data/x.parquet'``)."""
    if error.filename is not None or error.errno is None:
        return error
    return type(error)(error.errno, error.strerror, str(path))


class AtomicFile:
    """A file open for writing under a temporary name beside ``path``; closing it (or leaving
    its ``with`` block normally) renames it onto ``path``. An error inside the block, or a write
    that failed, removes the temporary and leaves ``path`` as it was; every ``OSError`` names
    ``path``. ``fsync=True`` flushes the data to the disk before the rename (for the files that
    say what is done, like the incremental manifest); without it a kill still leaves the old
    file or the new one, only a power loss may not. ``text``: ``encoding``, ``errors``,
    ``newline`` of a text mode."""

    def __init__(self, path: str | os.PathLike, mode: str = "wb", *, fsync: bool = False,
                 prefix: str | None = None, **text: Any) -> None:
        if mode.lstrip("wbt") or "w" not in mode:
            raise ValueError(f"AtomicFile writes a whole file ('w', 'wb'), not mode {mode!r}")
        self.path = Path(path)
        self.name = str(self.path)
        self.fsync = fsync
        self._failed = self._finished = False
        try:
            fd, self.temporary = temporary_beside(self.path, prefix)
        except OSError as exc:
            raise naming(exc, self.path) from exc
        try:
            self._file: IO[Any] = os.fdopen(fd, mode, **text)  # encoding, errors, newline
        except BaseException:
            os.close(fd)
            os.unlink(self.temporary)
            raise

    def write(self, data: Any) -> int:
        try:
            return self._file.write(data)
        except OSError as exc:
            self._failed = True
            raise naming(exc, self.path) from exc

    def flush(self) -> None:
        try:
            self._file.flush()
        except OSError as exc:
            self._failed = True
            raise naming(exc, self.path) from exc

    def __getattr__(self, name: str) -> Any:  # the rest of the file's interface (mode, tell, ...)
        return getattr(self._file, name)

    @property
    def closed(self) -> bool:
        return self._finished

    def close(self) -> None:
        """Rename the written file onto ``path`` (once)."""
        if self._finished:
            return
        self._finished = True
        try:
            if self._failed:
                raise OSError(5, "an earlier write failed; the previous file is kept")
            self._file.flush()
            if self.fsync:
                os.fsync(self._file.fileno())
            self._file.close()
            os.replace(self.temporary, self.path)
        except BaseException as exc:
            self._remove_temporary()
            if isinstance(exc, OSError):
                raise naming(exc, self.path) from exc
            raise

    def discard(self) -> None:
        """Remove the temporary; ``path`` stays as it was."""
        if not self._finished:
            self._finished = True
            self._remove_temporary()

    def _remove_temporary(self) -> None:
        try:
            self._file.close()  # closes the descriptor even when its last flush fails
        except OSError:
            pass
        Path(self.temporary).unlink(missing_ok=True)

    def __enter__(self) -> AtomicFile:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.discard()


def write_bytes(path: str | os.PathLike, data: bytes, fsync: bool = True) -> None:
    """Write ``data`` to ``path`` through a temporary name beside it, then rename: a reader sees
    the old file or the new one. ``fsync=False`` for bulk files a rerun re-derives (frames,
    features), where a flush per file would cost more than a crash can."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with AtomicFile(path, "wb", fsync=fsync) as fh:
        fh.write(data)


def swap_in(new: str | os.PathLike, final: str | os.PathLike) -> None:
    """Put the finished folder ``new`` at ``final`` (replacing what is there) by two renames on
    one file system: a reader sees the old folder or the new one, and a kill between the renames
    leaves the old one parked as ``.<name>.old``, which :func:`remove_stray_temporaries` puts back."""
    new, final = Path(new), Path(final)
    parked = final.with_name(f".{final.name}{PARKED}")
    shutil.rmtree(parked, ignore_errors=True)
    if final.exists():
        final.rename(parked)
    new.rename(final)
    shutil.rmtree(parked, ignore_errors=True)


def saving_folder(final: str | os.PathLike) -> Path:
    """``.<name>.saving`` beside ``final``, empty: where a folder is built before :func:`swap_in`."""
    final = Path(final)
    path = final.with_name(f".{final.name}{SAVING}")
    shutil.rmtree(path, ignore_errors=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path
