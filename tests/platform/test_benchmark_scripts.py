"""Every benchmark script still imports what it uses from the package: a renamed function
(``map_camera`` became ``map_cameras``) otherwise breaks a script nobody runs until its numbers
are wanted. Imported in a subprocess each, without running ``main``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = sorted((Path(__file__).resolve().parents[2] / "benchmarks").glob("*.py"))


def test_there_are_benchmark_scripts():
    assert len(BENCHMARKS) >= 10


@pytest.mark.parametrize("script", BENCHMARKS, ids=lambda p: p.stem)
def test_the_benchmark_script_imports(script):
    code = (
        "import importlib.util, sys; "
        f"spec = importlib.util.spec_from_file_location('bench', {str(script)!r}); "
        "module = importlib.util.module_from_spec(spec); spec.loader.exec_module(module)"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    assert done.returncode == 0, done.stderr[-2000:]
