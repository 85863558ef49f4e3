"""Shared fixtures: the project's own configuration, resolved for the test profile."""

from __future__ import annotations

import copy
import os
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from kedro.config import OmegaConfigLoader

from night_pipeline.geometry import camera_rotation, rotation_to_quaternion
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


def _toy_frames(
    root,
    traversal: str,
    n: int,
    offset: float = 0.0,
    size=(48, 40),
    night: bool = False,
    masked_every: int = 3,
) -> tuple[pd.DataFrame, dict[str, np.ndarray]]:
    """``n`` frames 1 m apart along x; each shows stripes whose phase follows the position, and
    every ``masked_every``-th frame a bright 'car' box that its dynamic mask covers."""
    w, h = size
    rows, masks = [], {}
    (root / traversal).mkdir(parents=True, exist_ok=True)
    xs = np.arange(w)[None, :]
    for i in range(n):
        pos = i + offset
        img = (127 + 100 * np.sin(xs / 5.0 + pos * 0.25) * np.ones((h, 1))).astype(np.uint8)
        mask = np.zeros((h, w), np.uint8)
        if masked_every and i % masked_every == 0:
            img[10:22, 8:24] = 250
            mask[10:22, 8:24] = 255
        if night:
            img = (img * 0.3).astype(np.uint8)
        fid = f"{traversal}_{i:03d}"
        rel = f"{traversal}/{fid}.png"
        cv2.imwrite(str(root / rel), img)
        q = rotation_to_quaternion(camera_rotation(0.02 * pos))
        rows.append(
            {
                "frame_id": fid,
                "traversal": traversal,
                "condition": "night" if night else "day",
                "camera": "cam0",
                "path": rel,
                "seq": i,
                "width": w,
                "height": h,
                "x": pos,
                "y": 0.1 * pos,
                "z": 1.4,
                "qw": q[0],
                "qx": q[1],
                "qy": q[2],
                "qz": q[3],
            }
        )
        masks[fid] = mask
    return pd.DataFrame(rows), masks


@pytest.fixture(scope="session")
def toy_frames():
    """A toy trajectory for the localization tests (frames on disk whose content follows the place)."""
    return _toy_frames
