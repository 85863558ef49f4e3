"""Two ``kedro run`` on one project at once: the second is refused, naming the run that holds the
data folder (pid, start time), and touches nothing; a killed run's lock is taken over.

The fault probe saw no lock and no warning: with different parameters the last to finish
silently overwrote the other's outputs, and both exited 0. The holder here is a real session
of a project copy (conf/test) stopped inside its node until the test sends it a line, so the
second run meets a run in progress without sleeps.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from night_pipeline.atomic import LOCK_FILE, SCRATCH

NODE = "validate_synthetic_parameters"
PROJECT = Path(__file__).resolve().parents[2]

HOLDER = r"""
import functools, os, signal, sys
from pathlib import Path

from kedro.framework.session import KedroSession
from kedro.framework.startup import bootstrap_project

from night_pipeline.synthetic import spec

project = Path(sys.argv[1])
real = spec.validate


@functools.wraps(real)
def holding(*args, **kwargs):  # what the node validate_synthetic_parameters calls first
    print("holding", flush=True)
    if sys.stdin.readline().strip() == "kill":
        os.kill(os.getpid(), signal.SIGKILL)
    return real(*args, **kwargs)


spec.validate = holding
bootstrap_project(project)
os.chdir(project)
with KedroSession.create(project_path=project, env="test") as session:
    session.run(pipeline_names=["synthetic"], node_names=[sys.argv[2]])
"""


def _env() -> dict:
    return {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true", "COLUMNS": "1000"}  # log lines unwrapped


def _kedro_run(project: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "kedro", "run", "--env", "test", "--pipelines", "synthetic", "--nodes", NODE],
        cwd=project, env=_env(), capture_output=True, text=True, timeout=300, check=False,
    )  # fmt: skip


@pytest.fixture
def project(tmp_path):
    """The project's pyproject.toml and conf/ (the package is the installed one)."""
    dest = tmp_path / "project"
    shutil.copytree(PROJECT / "conf", dest / "conf", ignore=shutil.ignore_patterns("local"))
    (dest / "conf" / "local").mkdir()
    (dest / "src").mkdir()
    shutil.copy(PROJECT / "pyproject.toml", dest)
    return dest


@pytest.fixture
def start_holder(tmp_path, project):
    driver = tmp_path / "holder.py"
    driver.write_text(HOLDER)
    procs = []

    def start() -> subprocess.Popen:
        proc = subprocess.Popen(
            [sys.executable, str(driver), str(project), NODE],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=_env(),
        )  # fmt: skip
        procs.append(proc)
        for line in proc.stdout:  # Kedro's log lines first
            if line.strip() == "holding":
                return proc
        raise AssertionError(f"the holder ended before its node ran (rc {proc.wait()})")

    yield start
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_a_second_run_is_refused_naming_the_holder_and_touches_nothing(project, start_holder):
    data = project / "data" / "test"
    holder = start_holder()
    record = json.loads((data / LOCK_FILE).read_text())
    assert record["pid"] == holder.pid
    # what the holder has in flight: a half-written output and a map build's temporary folder
    (data / "08_reporting").mkdir(parents=True, exist_ok=True)
    in_flight = data / "08_reporting" / ".matching_table.csv.tmp"
    in_flight.write_text("half")
    (data / SCRATCH / "night_pipeline_map_abc").mkdir(parents=True)
    second = _kedro_run(project)
    output = second.stdout + second.stderr
    assert second.returncode != 0, output[-3000:]
    assert "Error: another run is using the data folder data/test: " in output, output[-3000:]
    assert "Traceback" not in output, "one line naming the holder, not a traceback"
    assert f"pid {holder.pid}" in output and f"started {record['started']}" in output, output[-3000:]
    assert in_flight.read_text() == "half" and (data / SCRATCH / "night_pipeline_map_abc").is_dir()
    holder.communicate("go on\n")
    assert holder.returncode == 0
    assert (data / LOCK_FILE).read_text() == ""  # released at its end
    third = _kedro_run(project)  # the folder is free again: runs, and cleans what was left
    assert third.returncode == 0, third.stderr[-3000:]
    assert not in_flight.exists() and not (data / SCRATCH / "night_pipeline_map_abc").exists()


def test_a_killed_runs_lock_is_taken_over_by_the_next_run(project, start_holder):
    data = project / "data" / "test"
    holder = start_holder()
    record = json.loads((data / LOCK_FILE).read_text())
    holder.communicate("kill\n")
    assert holder.returncode == -signal.SIGKILL
    assert json.loads((data / LOCK_FILE).read_text()) == record  # the killed run's name is still there
    after = _kedro_run(project)
    output = after.stdout + after.stderr
    assert after.returncode == 0, output[-3000:]
    assert "taking over the lock" in output and f"pid {holder.pid}" in output, output[-3000:]
    assert (data / LOCK_FILE).read_text() == ""
