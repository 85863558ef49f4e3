"""One run at a time on a data folder.

Two runs writing one data folder overwrite each other's outputs and manifest records, and both
exit 0. :func:`acquire_run_lock` takes an exclusive ``flock`` on ``<folder>/.run.lock`` and writes
the holder into it (pid, host, start time, command); a second run is refused with
:class:`RunLocked`, which names the holder. The operating system releases the lock when the
process ends however it ends, so a killed run blocks nothing: the next run finds the lock free
but the file still naming its holder, takes it over and says so in the log. A clean release
empties the file (it is never deleted: a run that opened it before the deletion would lock a
file nobody else sees).
"""

from __future__ import annotations

import fcntl
import json
import logging
import os
import socket
import sys
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from night_pipeline.atomic import LOCK_FILE

logger = logging.getLogger(__name__)


class RunLocked(RuntimeError):
    """Another run holds the data folder."""


def describe_holder(holder: dict[str, Any] | None) -> str:
    if not holder:
        return "a run that has not written its name yet"
    return (
        f"pid {holder.get('pid')} on {holder.get('host')}, started {holder.get('started')}: "
        f"{holder.get('command')}"
    )


def _read_holder(fd: int) -> dict[str, Any] | None:
    raw = os.pread(fd, 65536, 0)
    if not raw.strip():
        return None
    try:
        return json.loads(raw)
    except ValueError:
        return {"pid": "?", "host": "?", "started": "?", "command": f"unreadable holder {raw[:80]!r}"}


def _alive(holder: dict[str, Any]) -> bool:
    if holder.get("host") != socket.gethostname() or not isinstance(holder.get("pid"), int):
        return False
    try:
        os.kill(holder["pid"], 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class RunLock:
    """The held lock of one data folder (:func:`acquire_run_lock`); :meth:`release` once done."""

    def __init__(self, path: Path, fd: int, holder: dict[str, Any]) -> None:
        self.path, self.fd, self.holder = path, fd, holder

    def release(self) -> None:
        if self.fd < 0:
            return
        try:
            os.ftruncate(self.fd, 0)  # a clean end: the next run has nothing to take over
        finally:
            fcntl.flock(self.fd, fcntl.LOCK_UN)
            os.close(self.fd)
            self.fd = -1

    def __enter__(self) -> RunLock:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.release()


def acquire_run_lock(folder: str | os.PathLike, command: str | None = None) -> RunLock:
    """Lock ``folder`` for this process, or raise :class:`RunLocked` naming the run that holds it.

    ``command``: what the holder is doing, for the message another run gives (default: this
    process's command line)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_FILE
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = _read_holder(fd)
        os.close(fd)
        raise RunLocked(
            f"another run is using the data folder {folder}: {describe_holder(holder)} (lock file "
            f"{path}). Wait for it to finish, or give this run another data_root."
        ) from None
    except BaseException:
        os.close(fd)
        raise
    previous = _read_holder(fd)
    if previous:
        state = "still running, but no longer holds it" if _alive(previous) else "no longer running"
        logger.warning(
            "taking over the lock %s of a run that ended without releasing it (%s; %s)",
            path,
            describe_holder(previous),
            state,
        )
    holder = {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "started": datetime.now(UTC).isoformat(timespec="seconds"),
        "command": command or " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]),
    }
    os.ftruncate(fd, 0)
    os.pwrite(fd, json.dumps(holder).encode(), 0)
    return RunLock(path, fd, holder)
