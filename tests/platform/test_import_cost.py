"""Registering the pipelines (what every ``kedro`` command does first) imports no heavy library:
torch and the rest are imported by the nodes that use them, when they run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[2]
HEAVY = (
    "torch",
    "torchvision",
    "torchmetrics",
    "captum",
    "pycolmap",
    "matplotlib",
    "scipy",
    "skimage",
    "distributed",
)

PROBE = """
import json, sys
from pathlib import Path
from kedro.framework.startup import bootstrap_project
bootstrap_project(Path(sys.argv[1]))
from kedro.framework.project import pipelines
names = sorted(pipelines)
for name in names:
    pipelines[name].nodes
print(json.dumps({"pipelines": names, "heavy": [m for m in sys.argv[2:] if m in sys.modules]}))
"""


def _probe(script: str) -> dict:
    """Run ``script`` in a fresh interpreter with the project and ``HEAVY``; its last line, as JSON."""
    done = subprocess.run(
        [sys.executable, "-c", script, str(PROJECT_ROOT), *HEAVY],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
        cwd=PROJECT_ROOT,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_registering_every_pipeline_imports_no_heavy_library():
    result = _probe(PROBE)
    assert {"__default__", "segmentation", "localization", "translation", "map_localization"} <= set(
        result["pipelines"]
    )
    assert result["heavy"] == []


def test_a_node_still_finds_its_library_when_it_runs():
    """The imports moved into the nodes resolve (a typo there would only show at run time)."""
    probe = (
        "import sys; from night_pipeline.segmentation.steps import _device; "
        "print(_device({'device': 'auto'}), 'torch' in sys.modules)"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True
    )
    assert done.stdout.split() == ["cpu", "True"]


def test_loading_the_config_shows_no_deprecation_box_of_kedros_own():
    probe = ("import night_pipeline.settings; from kedro.config import OmegaConfigLoader; "
             "OmegaConfigLoader(conf_source='conf', base_env='base', default_run_env='local')['parameters']")
    done = subprocess.run([sys.executable, "-W", "default", "-c", probe], capture_output=True, text=True,
                          timeout=120, check=True, cwd=PROJECT_ROOT)
    assert "register_new_resolver" not in done.stdout + done.stderr  # Kedro may log warnings to stdout


FINGERPRINT_PROBE = """
import json, sys
from pathlib import Path
from kedro.framework.startup import bootstrap_project
bootstrap_project(Path(sys.argv[1]))
from kedro.framework.project import pipelines
from night_pipeline.incremental.codehash import function_fingerprint
from night_pipeline.datasets.torch_model_dataset import TorchModelDataset
prints = {n.name: function_fingerprint(n.func, "night_pipeline") for n in pipelines["__default__"].nodes}
print(json.dumps({"nodes": len(prints), "heavy": [m for m in sys.argv[2:] if m in sys.modules]}))
"""


def test_planning_a_run_imports_no_heavy_library():
    """What a no-op ``kedro run`` does beyond registering: the code fingerprint of every node (it
    used ``importlib.util.find_spec``, which imports a module's parents, and so imported torch
    through ``translation.base``) and a catalog holding the torch model dataset."""
    result = _probe(FINGERPRINT_PROBE)
    assert result["nodes"] > 40
    assert result["heavy"] == []
