"""A COLMAP reference model (``cameras``, ``images``, ``points3D``, ``.bin`` or ``.txt``), read with
pycolmap into the project's pose table and camera entries (see :mod:`night_pipeline.formats`),
and written back with pycolmap.

COLMAP stores each image's ``cam_from_world`` (world → camera) and names cameras by integer id;
the pose table holds camera → world and names each image's camera by that id as a string. Any
camera model COLMAP has is kept with its parameters (PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, ...):
pycolmap's triangulation and PnP apply the distortion themselves, so nothing is undistorted.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from night_pipeline.formats.poses_file import camera_to_world, world_to_camera
from night_pipeline.mapping.evaluate import POSE

POSE_TABLE_COLUMNS = ["name", "camera", *POSE]
MODEL_FILES = ("cameras", "images", "points3D")


def parameter_names(model: str) -> list[str]:
    """COLMAP's names of a camera model's parameters (``PINHOLE``: fx, fy, cx, cy)."""
    import pycolmap

    try:
        camera = pycolmap.Camera.create_from_model_name(1, str(model).upper(), 1.0, 1, 1)
    except (ValueError, RuntimeError, TypeError):
        camera = None
    if camera is None or camera.model.name == "INVALID":
        raise ValueError(f"unknown COLMAP camera model {model!r}") from None
    return [p.strip() for p in camera.params_info.split(",")]


def camera_entry(camera) -> dict:
    """The entry of a ``pycolmap.Camera``: model, width, height and each parameter by name."""
    names = parameter_names(camera.model.name)
    entry = {"model": camera.model.name, "width": int(camera.width), "height": int(camera.height)}
    entry.update({n: float(v) for n, v in zip(names, camera.params, strict=True)})
    return entry


def entry_params(entry: Mapping, where: str = "camera") -> list[float]:
    """The parameter vector of a camera entry, in COLMAP's order; a missing one is named."""
    names = parameter_names(entry.get("model", "PINHOLE"))
    missing = [n for n in ("width", "height", *names) if n not in entry]
    if missing:
        raise ValueError(f"{where}: a {entry.get('model', 'PINHOLE')} camera needs {missing}")
    return [float(entry[n]) for n in names]


def colmap_camera(entry: Mapping, camera_id: int = 1, where: str = "camera"):
    """A ``pycolmap.Camera`` of a camera entry."""
    import pycolmap

    return pycolmap.Camera(
        model=str(entry.get("model", "PINHOLE")).upper(),
        width=int(entry["width"]) if "width" in entry else 0,
        height=int(entry["height"]) if "height" in entry else 0,
        params=entry_params(entry, where),
        camera_id=int(camera_id),
    )


@dataclass(frozen=True)
class ReferenceModel:
    """A reference model: ``poses`` (the pose table, by name), ``cameras`` (camera id as a
    string → entry) and ``points3D`` (``point3D_id, x, y, z, error, track_length``)."""

    poses: pd.DataFrame
    cameras: dict[str, dict]
    points3D: pd.DataFrame


def _model_format(path: Path) -> str:
    for ext in (".bin", ".txt"):
        if all((path / f"{name}{ext}").is_file() for name in MODEL_FILES):
            return ext
    raise ValueError(
        f"COLMAP model {path}: expected cameras, images and points3D as .bin or .txt, found "
        f"{sorted(p.name for p in path.iterdir()) if path.is_dir() else 'no folder'}"
    )


def read_model(path: str | os.PathLike) -> ReferenceModel:
    """Read a COLMAP model folder (binary preferred where both are present, as COLMAP does).
    Images without a pose get NaN poses."""
    import pycolmap

    path = Path(path)
    ext = _model_format(path)
    rec = pycolmap.Reconstruction()
    (rec.read_binary if ext == ".bin" else rec.read_text)(str(path))
    cameras = {str(cid): camera_entry(c) for cid, c in sorted(rec.cameras.items())}
    rows, qt = [], []
    for image in rec.images.values():
        rows.append((image.name, str(image.camera_id)))
        if image.has_pose:
            rigid = image.cam_from_world()
            x, y, z, w = np.asarray(rigid.rotation.quat, float)  # pycolmap: scalar last
            qt.append([w, x, y, z, *np.asarray(rigid.translation, float)])
        else:
            qt.append([np.nan] * 7)
    qt = np.array(qt, float).reshape(-1, 7)
    poses = np.full((len(qt), 7), np.nan)
    posed = np.isfinite(qt).all(1)
    if posed.any():
        poses[posed] = camera_to_world(qt[posed])
    table = pd.DataFrame(rows, columns=["name", "camera"])
    table[POSE] = poses
    points = pd.DataFrame(
        [(pid, *p.xyz, p.error, p.track.length()) for pid, p in sorted(rec.points3D.items())],
        columns=["point3D_id", "x", "y", "z", "error", "track_length"],
    )
    return ReferenceModel(table.sort_values("name", ignore_index=True), cameras, points)


def _camera_ids(cameras: Mapping[str, Mapping]) -> dict[str, int]:
    """COLMAP ids of named cameras: the names themselves when they are all integers (a model
    read back keeps its ids), else 1, 2, ... in sorted order."""
    names = sorted(cameras, key=str)
    if all(str(n).isdigit() and int(n) > 0 for n in names):
        return {str(n): int(n) for n in names}
    return {str(n): i for i, n in enumerate(names, start=1)}


def reconstruction(
    poses: pd.DataFrame, cameras: Mapping[str, Mapping], keypoints: Mapping[str, np.ndarray] | None = None
):
    """A ``pycolmap.Reconstruction`` of a pose table (every row posed) and its cameras, each
    image holding its ``keypoints`` (COLMAP pixel coordinates) where given."""
    import pycolmap

    ids = _camera_ids(cameras)
    missing = sorted(set(poses["camera"].astype(str)) - set(ids))
    if missing:
        raise ValueError(
            f"COLMAP model: camera(s) {missing} of the pose table have no entry (known: {sorted(ids)})"
        )
    values = poses[POSE].to_numpy(float)
    bad = ~np.isfinite(values).all(1)
    if bad.any():
        raise ValueError(
            f"COLMAP model: {int(bad.sum())} image(s) without a pose, e.g. {poses['name'][bad].tolist()[:5]}"
        )
    rec = pycolmap.Reconstruction()
    for name, cid in ids.items():
        rec.add_camera_with_trivial_rig(colmap_camera(cameras[name], cid, where=f"camera {name!r}"))
    qt = world_to_camera(values) if len(values) else np.empty((0, 7))
    for image_id, (name, cam, q_t) in enumerate(
        zip(poses["name"], poses["camera"], qt, strict=True), start=1
    ):
        kps = (
            np.empty((0, 2))
            if keypoints is None
            else np.asarray(keypoints.get(name, np.empty((0, 2))), float)
        )
        image = pycolmap.Image(
            name=str(name), keypoints=kps.reshape(-1, 2), camera_id=ids[str(cam)], image_id=image_id
        )
        w, x, y, z = q_t[:4]
        rigid = pycolmap.Rigid3d(pycolmap.Rotation3d(np.array([x, y, z, w])), q_t[4:])
        rec.add_image_with_trivial_frame(image, rigid)
    return rec


def write_model(
    path: str | os.PathLike,
    poses: pd.DataFrame,
    cameras: Mapping[str, Mapping],
    text: bool = False,
    keypoints: Mapping[str, np.ndarray] | None = None,
) -> None:
    """Write a pose table and its cameras as a COLMAP model (``.bin``, or ``.txt`` with ``text``)
    into the folder ``path``; the model has no 3-D points (hloc's triangulation adds them)."""
    rec = reconstruction(poses, cameras, keypoints)
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    # written beside, then each file renamed into place: no half-written file under its name
    with tempfile.TemporaryDirectory(prefix=".colmap_model.", dir=path) as tmp:
        (rec.write_text if text else rec.write_binary)(tmp)
        for written in Path(tmp).iterdir():
            os.replace(written, path / written.name)
