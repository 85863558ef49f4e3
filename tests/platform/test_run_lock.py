"""``night_pipeline.run_lock`` and ``RunGuardHooks``: one run at a time per data folder.

The ``kedro run`` cases (a second run refused naming the holder, a killed run's lock taken over)
are in ``tests/bad_input/test_two_runs_at_once.py``; here the lock's pieces, in and across
processes, without sleeps (the holder says when it holds the lock, and waits for a line)."""

from __future__ import annotations

import json
import logging
import os
import signal
import socket
import subprocess
import sys
import tempfile
from pathlib import Path
from types import SimpleNamespace

import pytest

from night_pipeline.atomic import LOCK_FILE, SCRATCH
from night_pipeline.hooks import RunGuardHooks
from night_pipeline.run_lock import RunLocked, acquire_run_lock

HOLDER = r"""
import sys
from night_pipeline.run_lock import acquire_run_lock
lock = acquire_run_lock(sys.argv[1], command="kedro run --env test")
print("holding", flush=True)
if sys.stdin.readline().strip() == "kill":
    import os, signal
    os.kill(os.getpid(), signal.SIGKILL)
lock.release()
"""


@pytest.fixture
def holder(tmp_path):
    """Start a process holding the lock of ``tmp_path / 'data'``; ``holder.proc`` until it ends."""
    procs = []

    def start() -> subprocess.Popen:
        proc = subprocess.Popen(
            [sys.executable, "-c", HOLDER, str(tmp_path / "data")],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        assert proc.stdout.readline().strip() == "holding"
        procs.append(proc)
        return proc

    yield start
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_a_second_lock_is_refused_naming_the_holder(tmp_path, holder):
    proc = holder()
    written = json.loads((tmp_path / "data" / LOCK_FILE).read_text())
    assert written["pid"] == proc.pid and written["host"] == socket.gethostname()
    with pytest.raises(RunLocked) as err:
        acquire_run_lock(tmp_path / "data")
    message = str(err.value)
    assert (
        f"pid {proc.pid} on {socket.gethostname()}, started {written['started']}: kedro run --env test"
        in message
    )
    assert str(tmp_path / "data" / LOCK_FILE) in message
    proc.communicate("release\n")
    assert proc.returncode == 0
    assert (tmp_path / "data" / LOCK_FILE).read_text() == "", "a clean release leaves nothing to take over"
    with acquire_run_lock(tmp_path / "data") as lock:  # free again
        assert lock.holder["pid"] == os.getpid()


def test_a_killed_holders_lock_is_taken_over_and_said_so(tmp_path, holder, caplog):
    proc = holder()
    started = json.loads((tmp_path / "data" / LOCK_FILE).read_text())["started"]
    proc.communicate("kill\n")
    assert proc.returncode == -signal.SIGKILL
    with caplog.at_level(logging.WARNING, logger="night_pipeline.run_lock"):
        lock = acquire_run_lock(tmp_path / "data", command="the next run")
    try:
        assert json.loads((tmp_path / "data" / LOCK_FILE).read_text())["command"] == "the next run"
    finally:
        lock.release()
    [record] = [r for r in caplog.records if "taking over" in r.getMessage()]
    assert f"pid {proc.pid}" in record.getMessage() and started in record.getMessage()
    assert "no longer running" in record.getMessage()


def test_a_lock_left_by_a_live_process_that_no_longer_holds_it_is_taken_over(tmp_path, caplog):
    """The holder's record names a live process (this one) but no flock is held: taken over."""
    folder = tmp_path / "data"
    folder.mkdir()
    record = {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "started": "2026-01-01T00:00:00+00:00",
        "command": "kedro run",
    }
    (folder / LOCK_FILE).write_text(json.dumps(record))
    with caplog.at_level(logging.WARNING, logger="night_pipeline.run_lock"), acquire_run_lock(folder):
        pass
    assert any("still running, but no longer holds it" in r.getMessage() for r in caplog.records)


class _Catalog:
    def __contains__(self, name):
        return False


def _hooks(data: Path) -> RunGuardHooks:
    hooks = RunGuardHooks()
    hooks.after_context_created(SimpleNamespace(config_loader={"globals": {"data_root": str(data)}}))
    return hooks


def _start(hooks: RunGuardHooks) -> None:
    hooks.before_pipeline_run({}, SimpleNamespace(all_outputs=set), _Catalog())


def test_the_guard_holds_the_lock_for_the_run_and_releases_it_after_a_failure(tmp_path):
    data = tmp_path / "data"
    hooks = _hooks(data)
    _start(hooks)
    assert json.loads((data / LOCK_FILE).read_text())["pid"] == os.getpid()
    with pytest.raises(RunLocked):
        _start(_hooks(data))  # a second session in the same process is refused too
    hooks.on_pipeline_error()
    assert (data / LOCK_FILE).read_text() == ""
    with acquire_run_lock(data):
        pass


def test_a_refused_run_touches_nothing_in_the_data_folder(tmp_path, holder):
    """The lock comes first: the refused run must not remove the running one's temporaries."""
    data = tmp_path / "data"
    proc = holder()
    (data / "08_reporting").mkdir()
    in_flight = data / "08_reporting" / ".table.csv.tmp"
    in_flight.write_text("being written")
    (data / SCRATCH / "night_pipeline_map_x").mkdir(parents=True)
    before = tempfile.tempdir, os.environ.get("TMPDIR")
    with pytest.raises(RunLocked):
        _start(_hooks(data))
    assert in_flight.read_text() == "being written" and (data / SCRATCH / "night_pipeline_map_x").is_dir()
    assert (tempfile.tempdir, os.environ.get("TMPDIR")) == before
    proc.communicate("release\n")


def test_the_guard_points_tempfile_at_the_scratch_folder_until_the_run_ends(tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", "/somewhere")
    monkeypatch.setattr(tempfile, "tempdir", None)
    data = tmp_path / "data"
    hooks = _hooks(data)
    _start(hooks)
    try:
        assert tempfile.gettempdir() == str((data / SCRATCH).resolve())
        assert os.environ["TMPDIR"] == str((data / SCRATCH).resolve())  # for worker processes
    finally:
        hooks.after_pipeline_run()
    assert tempfile.tempdir is None and os.environ["TMPDIR"] == "/somewhere"
