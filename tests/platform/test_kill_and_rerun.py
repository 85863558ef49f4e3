"""A run killed (SIGKILL) during ingestion, during pairing and while the manifest is written:
the next plain ``kedro run`` heals it to byte-identical outputs and leaves no temporary file."""

from __future__ import annotations

import csv
import hashlib
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from night_pipeline.atomic import TEMPORARY_NAME

PIPES = "ingestion,pairing"

# Runs the two pipelines of a project copy (forced, so every node runs) with one function
# patched to kill the process at its n-th call: a kill at a known point, without sleeps.
DRIVER = r'''
import os, signal, sys
from pathlib import Path

point, project = sys.argv[1], Path(sys.argv[2])
calls = []


def kill_at(n, real):
    def patched(*args, **kwargs):
        calls.append(1)
        if len(calls) == n:
            os.kill(os.getpid(), signal.SIGKILL)
        return real(*args, **kwargs)
    return patched


if point == "ingestion":
    import night_pipeline.ingestion.stream as target
    target._inspect = kill_at(5, target._inspect)
elif point == "pairing":
    import night_pipeline.pairing.pairing as target
    target.verify_pair = kill_at(3, target.verify_pair)
elif point == "manifest":
    import json
    import night_pipeline.incremental.manifest as target

    def half_then_kill(payload, fh, **kwargs):
        calls.append(1)
        if len(calls) == 3:  # the third manifest write: half a file under the temporary name
            fh.write(json.dumps(payload)[:100])
            fh.flush()
            os.kill(os.getpid(), signal.SIGKILL)
        json.dump(payload, fh, **kwargs)

    target.json = type("json", (), {"dump": staticmethod(half_then_kill), "loads": staticmethod(json.loads)})

from kedro.framework.session import KedroSession
from kedro.framework.startup import bootstrap_project
from night_pipeline.runners import IncrementalRunner

bootstrap_project(project)
os.chdir(project)
with KedroSession.create(project_path=project, env="test") as session:
    session.run(pipeline_names=sys.argv[3].split(","), runner=IncrementalRunner(force=True))
'''


def _env() -> dict:
    return {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"}


def _outputs(project: Path) -> dict[str, str]:
    """SHA-256 of every output the two pipelines write (not the timings or the manifest)."""
    data = project / "data" / "test"
    out = {}
    for layer in ("02_intermediate", "03_primary", "08_reporting"):
        for path in sorted((data / layer).rglob("*")):
            if path.is_file() and not path.name.startswith("run_timings"):
                out[str(path.relative_to(data))] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


def _temporaries(project: Path) -> list[str]:
    return [str(p) for p in (project / "data").rglob("*") if TEMPORARY_NAME.match(p.name)]


def _kedro_run(project: Path, *args: str) -> None:
    done = subprocess.run([sys.executable, "-m", "kedro", "run", "--env", "test", *args], cwd=project,
                          env=_env(), capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-3000:]


@pytest.fixture(scope="module")
def project(tmp_path_factory, project_copier):
    root = project_copier(tmp_path_factory.mktemp("kill_project"))
    _kedro_run(root, "--pipelines", f"synthetic,{PIPES}")
    return root


@pytest.mark.parametrize("point", ["ingestion", "pairing", "manifest"])
def test_a_killed_run_heals_to_identical_outputs(project, tmp_path, point):
    reference = _outputs(project)
    assert {"02_intermediate/frame_index.parquet", "03_primary/frame_pairs.parquet"} <= set(reference)
    driver = tmp_path / "driver.py"
    driver.write_text(DRIVER)
    killed = subprocess.run([sys.executable, str(driver), point, str(project), PIPES], env=_env(),
                            capture_output=True, text=True, timeout=300, check=False)
    assert killed.returncode == -signal.SIGKILL, killed.stderr[-3000:]
    if point == "manifest":
        assert any(".manifest-" in p for p in _temporaries(project))  # the case this point is about
    if point == "pairing":  # no hook sees a kill: the timings as they stood when it came
        _assert_stopped_in_pairing(project)
    _kedro_run(project, "--pipelines", PIPES)
    assert _outputs(project) == reference
    assert _temporaries(project) == []


def _assert_stopped_in_pairing(project: Path) -> None:
    with open(project / "data" / "test" / "08_reporting" / "run_timings.csv") as fh:
        rows = list(csv.DictReader(fh))
    status = {r["node"]: r["status"] for r in rows}
    assert {status[n] for n in ("list_frames", "build_frame_index")} == {"run"}
    running = [r for r in rows if r["status"] == "running"]
    # the node verifying pairs was killed in it; the nodes reading its table never started
    assert [r["pipeline"] for r in running] == ["pairing"] and running[0]["started"]
    assert status["evaluate_pairs"] == "pending" and len({r["run_id"] for r in rows}) == 1
    assert set(status.values()) == {"run", "running", "pending"}


def test_temporary_files_get_an_ordinary_files_mode(tmp_path):
    """mkstemp makes 0600 files; renamed onto an output they would hide it from other users."""
    from night_pipeline.atomic import temporary_beside

    umask = os.umask(0o022)
    try:
        fd, name = temporary_beside(tmp_path / "out.json")
        os.close(fd)
    finally:
        os.umask(umask)
    assert TEMPORARY_NAME.match(Path(name).name) and (os.stat(name).st_mode & 0o777) == 0o644
