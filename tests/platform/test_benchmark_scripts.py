"""Every benchmark script still imports what it uses from the package: a renamed function
(``map_camera`` became ``map_cameras``) otherwise breaks a script nobody runs until its numbers
are wanted. All imported in one subprocess (the imports are the cost), without running ``main``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BENCHMARKS = sorted((Path(__file__).resolve().parents[2] / "benchmarks").glob("*.py"))

IMPORT_EACH = """
import importlib.util, json, sys, traceback
failed = {}
for path in sys.argv[1:]:
    try:
        spec = importlib.util.spec_from_file_location("bench", path)
        spec.loader.exec_module(importlib.util.module_from_spec(spec))
    except Exception:
        failed[path] = traceback.format_exc(limit=3)
print(json.dumps(failed))
"""


def test_every_benchmark_script_imports():
    assert len(BENCHMARKS) >= 10
    done = subprocess.run(
        [sys.executable, "-c", IMPORT_EACH, *map(str, BENCHMARKS)],
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    failed = json.loads(done.stdout.strip().splitlines()[-1])
    assert failed == {}, "\n".join(f"{Path(p).name}:\n{tb}" for p, tb in failed.items())
