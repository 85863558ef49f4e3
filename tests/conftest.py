"""Shared fixtures: the project's own configuration, resolved for the test profile."""

from __future__ import annotations

import copy
import os
from pathlib import Path

import pytest
from kedro.config import OmegaConfigLoader

from night_pipeline.settings import CONFIG_LOADER_ARGS

os.environ.setdefault("KEDRO_DISABLE_TELEMETRY", "true")
PROJECT_ROOT = Path(__file__).resolve().parents[1]
SHARED = PROJECT_ROOT.parent / "shared"


def load_parameters(env: str = "test") -> dict:
    """Parameters of ``conf/base`` merged with ``conf/<env>``, as ``kedro run --env`` sees them."""
    args = {k: v for k, v in CONFIG_LOADER_ARGS.items() if k != "default_run_env"}
    loader = OmegaConfigLoader(conf_source=str(PROJECT_ROOT / "conf"), env=env, **args)
    return loader["parameters"]


@pytest.fixture(scope="session")
def test_parameters() -> dict:
    return load_parameters("test")


@pytest.fixture
def synthetic_params(test_parameters, tmp_path) -> dict:
    """The test profile's synthetic parameters, writing into a fresh temporary raw root."""
    params = copy.deepcopy(test_parameters["synthetic"])
    params["raw_root"] = str(tmp_path / "raw")
    return params
