"""Shared fixtures: the project's own configuration, resolved for the test profile."""

from __future__ import annotations

import copy
import os
import tempfile
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pandas as pd
import pytest
from kedro.config import OmegaConfigLoader

from night_pipeline.geometry import Intrinsics, camera_rotation, rotation_to_quaternion
from night_pipeline.mapping.sfm_map import SfMMap, build_map
from night_pipeline.settings import CONFIG_LOADER_ARGS

os.environ.setdefault("KEDRO_DISABLE_TELEMETRY", "true")
PROJECT_ROOT = Path(__file__).resolve().parents[1]
SHARED = PROJECT_ROOT.parent / "shared"


def load_parameters(env: str = "test") -> dict:
    """Parameters of ``conf/base`` merged with ``conf/<env>``, as ``kedro run --env`` sees them."""
    args = {k: v for k, v in CONFIG_LOADER_ARGS.items() if k != "default_run_env"}
    loader = OmegaConfigLoader(conf_source=str(PROJECT_ROOT / "conf"), env=env, **args)
    return loader["parameters"]


@pytest.fixture(scope="session", autouse=True)
def _temporary_files_in_pytest_folder(tmp_path_factory):
    """Nodes called directly, outside ``kedro run``'s guard, make their temporary folders in the
    system temp folder and hand them on (the maps' ``night_pipeline_maps_*``, about 8 MB each:
    359 of them, 1.9 GB, had piled up in /tmp from suites and mutation runs); under pytest's base
    folder they go with it (pytest keeps the last three)."""
    folder = str(tmp_path_factory.mktemp("tempfile"))
    patch = pytest.MonkeyPatch()
    patch.setattr(tempfile, "tempdir", folder)
    patch.setenv("TMPDIR", folder)  # worker processes
    yield folder
    patch.undo()


@pytest.fixture(scope="session")
def test_parameters() -> dict:
    return load_parameters("test")


@pytest.fixture
def synthetic_params(test_parameters, tmp_path) -> dict:
    """The test profile's synthetic parameters, writing into a fresh temporary raw root."""
    params = copy.deepcopy(test_parameters["synthetic"])
    params["raw_root"] = str(tmp_path / "raw")
    return params


TOY_SIZE, TOY_MASKED_EVERY = (48, 40), 3  # frame (w, h); every third frame shows a 'car'


def _toy_frames(
    root, traversal: str, n: int, offset: float = 0.0, night: bool = False
) -> tuple[pd.DataFrame, dict[str, np.ndarray]]:
    """``n`` frames 1 m apart along x; each shows stripes whose phase follows the position, and
    every ``TOY_MASKED_EVERY``-th frame a bright 'car' box that its dynamic mask covers."""
    w, h = TOY_SIZE
    masked_every = TOY_MASKED_EVERY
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


# --- a constructed scene with exact geometry, for the map and its localizer --------------------
# A textured facade (the plane y = WALL_Y) seen by cameras driving along x and looking north,
# rendered by the plane's homography.

WALL_Y = 10.0            # metres: the depth of every scene point from a camera at y = 0
TEXEL_M = 0.02           # texture resolution
WALL_ORIGIN = (-12.0, 6.0)   # (x, z) of the texture's top-left texel
INTRINSICS = Intrinsics.from_fov(320, 240, 60.0)
FAST_SIFT = {"base": "sift", "max_keypoints": 1500}


def wall_texture(seed: int, shape=(600, 1400)) -> np.ndarray:
    """Rectangles and discs of random grey on noise: corners and blobs for SIFT and ORB."""
    rng = np.random.default_rng(seed)
    tex = cv2.GaussianBlur((rng.random(shape) * 255).astype(np.float32), (0, 0), 3)
    tex = cv2.normalize(tex, None, 60, 190, cv2.NORM_MINMAX)
    for _ in range(900):
        x, y = int(rng.integers(0, shape[1])), int(rng.integers(0, shape[0]))
        w, h = (int(v) for v in rng.integers(6, 40, size=2))
        grey = float(rng.integers(0, 256))
        if rng.random() < 0.5:
            cv2.rectangle(tex, (x, y), (x + w, y + h), grey, -1)
        else:
            cv2.circle(tex, (x, y), w // 2, grey, -1)
    return tex.astype(np.uint8)


def pose_at(x: float, y: float = 0.0, z: float = 1.5, heading_deg: float = 90.0) -> tuple[np.ndarray, ...]:
    return np.array([x, y, z], float), camera_rotation(np.radians(heading_deg))


def render(texture: np.ndarray, centre: np.ndarray, rotation_wc: np.ndarray,
           intrinsics: Intrinsics = INTRINSICS) -> np.ndarray:
    """The facade seen from a camera: texel (i, j) is the world point (x0 + i s, WALL_Y, z0 - j s)."""
    R_cw = rotation_wc.T
    K = intrinsics.matrix
    origin = np.array([WALL_ORIGIN[0], WALL_Y, WALL_ORIGIN[1]])
    H = K @ np.stack([R_cw @ [TEXEL_M, 0, 0], R_cw @ [0, 0, -TEXEL_M], R_cw @ (origin - centre)], axis=1)
    to_opencv = np.array([[1, 0, -0.5], [0, 1, -0.5], [0, 0, 1.0]])  # COLMAP pixel origin -> OpenCV's
    return cv2.warpPerspective(texture, to_opencv @ H, (intrinsics.width, intrinsics.height),
                               flags=cv2.INTER_LINEAR, borderValue=0)


def frame_table(root, texture, xs, traversal: str, condition: str = "day") -> pd.DataFrame:
    rows = []
    for i, x in enumerate(xs):
        c, r = pose_at(float(x))
        fid = f"{traversal}_{i:05d}"
        rel = f"{traversal}/cam0/{fid}.png"
        (root / traversal / "cam0").mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(root / rel), render(texture, c, r))
        q = rotation_to_quaternion(r)
        rows.append({"frame_id": fid, "traversal": traversal, "condition": condition, "camera": "cam0",
                     "path": rel, "width": INTRINSICS.width, "height": INTRINSICS.height,
                     "x": c[0], "y": c[1], "z": c[2], "qw": q[0], "qx": q[1], "qy": q[2], "qz": q[3]})
    return pd.DataFrame(rows)


@pytest.fixture(scope="session")
def wall() -> SimpleNamespace:
    """The wall scene's constants and functions, for tests that render their own views."""
    return SimpleNamespace(WALL_Y=WALL_Y, INTRINSICS=INTRINSICS, FAST_SIFT=FAST_SIFT, texture=wall_texture,
                           pose_at=pose_at, render=render, frame_table=frame_table)


@pytest.fixture(scope="session")
def wall_scene(tmp_path_factory):
    root = tmp_path_factory.mktemp("wall_scene")
    texture = wall_texture(0)
    frames = frame_table(root, texture, np.arange(0.0, 8.5, 1.0), "day_1")
    return {"root": root, "texture": texture, "frames": frames}


@pytest.fixture(scope="session")
def wall_map(wall_scene, tmp_path_factory) -> tuple[SfMMap, dict]:
    out = tmp_path_factory.mktemp("wall_map") / "map"
    stats = build_map(wall_scene["frames"], wall_scene["root"], INTRINSICS, out, features=FAST_SIFT,
                      min_points=100, progress=False, name="day_1")
    return SfMMap(out), stats

