"""VisualSFM's NVM_V3 model (Aachen Day-Night's ``aachen_cvpr2018_db.nvm``, RobotCar Seasons'
reference models), read into the project's pose table.

An NVM file lists, after the ``NVM_V3`` header, the number of images and one line per image::

    <name> <focal length> <qw qx qy qz> <cx cy cz> <radial distortion> 0

where the quaternion (scalar first) is the *world → camera* rotation ``R_cw`` and ``c`` is the
camera *centre* in the world (not COLMAP's translation ``t = -R_cw · c``), camera axes as
OpenCV's; then the number of points and one line per point, ``x y z r g b n`` and ``n``
measurements ``<image index> <feature index> <x> <y>`` (pixels relative to the image centre).
hloc's ``colmap_from_nvm.py`` reads it the same way. The pose table keeps the centre and
``R_wc = R_cw^T``: the quaternion is conjugated. NVM holds neither image sizes nor principal
points, so the cameras come from an intrinsics list (:mod:`night_pipeline.formats.query_list`,
Aachen's ``database_intrinsics.txt``), one camera per image, as hloc takes them; the NVM's own
focal length and radial distortion (VisualSFM's, applied to the measurement:
``undistorted = (1 + r·|m|²) · m``) are kept in the table's ``nvm_focal`` and ``nvm_radial``.
Only the first model of a file is read.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from night_pipeline.localization.errors import normalise_quaternions
from night_pipeline.mapping.evaluate import POSE


@dataclass(frozen=True)
class NVMModel:
    """``poses`` (``name, camera, x, y, z, qw, qx, qy, qz, nvm_focal, nvm_radial``), ``cameras``
    (image name → camera entry, from the intrinsics list; empty without one) and ``points3D``
    (``x, y, z, r, g, b, track_length``)."""

    poses: pd.DataFrame
    cameras: dict[str, dict]
    points3D: pd.DataFrame


def _lines(path: Path) -> Iterator[tuple[int, list[str]]]:
    with open(path) as f:
        for lineno, line in enumerate(f, start=1):
            fields = line.split()
            if fields and not fields[0].startswith("#"):
                yield lineno, fields


def _count(lines: Iterator[tuple[int, list[str]]], path: Path, what: str) -> int:
    try:
        lineno, fields = next(lines)
    except StopIteration:
        raise ValueError(f"{path}: ends before the number of {what}") from None
    if len(fields) != 1 or not fields[0].isdigit():
        raise ValueError(f"{path}:{lineno}: expected the number of {what}, got {' '.join(fields)!r}")
    return int(fields[0])


def _numbers(fields: list[str], where: str) -> np.ndarray:
    try:
        return np.array([float(v) for v in fields], float)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def read_nvm(
    path: str | os.PathLike, intrinsics: Mapping[str, Mapping] | None = None, points: bool = True
) -> NVMModel:
    """Read the first model of an NVM_V3 file; ``intrinsics`` (image name → camera entry, e.g.
    :func:`~night_pipeline.formats.query_list.read_query_list` of the dataset's intrinsics file)
    gives each image its camera, and every image must have one. ``points=False`` skips the
    points (hloc's ``skip_points``). A malformed line raises ``ValueError`` naming file and line."""
    path = Path(path)
    lines = _lines(path)
    lineno, header = next(lines, (1, []))
    if not header or not header[0].startswith("NVM_V3"):
        raise ValueError(f"{path}:{lineno}: not an NVM_V3 file (header {' '.join(header)!r})")
    if header[0] != "NVM_V3":
        raise ValueError(f"{path}:{lineno}: {header[0]} (rotation matrices) is not read; only NVM_V3")
    rows, seen = [], {}
    for _ in range(_count(lines, path, "images")):
        lineno, fields = next(lines, (None, []))
        where = f"{path}:{lineno}"
        if lineno is None:
            raise ValueError(f"{path}: ends before its last image line")
        if len(fields) < 10:
            raise ValueError(
                f"{where}: expected 'name f qw qx qy qz cx cy cz r 0', got {len(fields)} field(s)"
            )
        f, qw, qx, qy, qz, cx, cy, cz, r = _numbers(fields[1:10], where)
        if not np.isfinite([f, qw, qx, qy, qz, cx, cy, cz, r]).all() or not any((qw, qx, qy, qz)):
            raise ValueError(f"{where}: the pose must be finite with a non-zero quaternion")
        if fields[0] in seen:
            raise ValueError(f"{where}: image {fields[0]!r} already on line {seen[fields[0]]}")
        seen[fields[0]] = lineno
        q_wc = normalise_quaternions([qw, -qx, -qy, -qz])[0]  # R_wc = R_cw^T
        rows.append(
            {
                "name": fields[0],
                "camera": fields[0],
                "x": cx,
                "y": cy,
                "z": cz,
                **dict(zip(POSE[3:], q_wc, strict=True)),
                "nvm_focal": f,
                "nvm_radial": r,
            }
        )
    poses = pd.DataFrame(rows, columns=["name", "camera", *POSE, "nvm_focal", "nvm_radial"])
    point_rows = []
    if points:
        for _ in range(_count(lines, path, "points")):
            lineno, fields = next(lines, (None, []))
            if lineno is None:
                raise ValueError(f"{path}: ends before its last point line")
            values = _numbers(fields, f"{path}:{lineno}")
            if len(values) < 7 or len(values) != 7 + 4 * int(values[6]):
                raise ValueError(f"{path}:{lineno}: expected 'x y z r g b n' and n measurements of 4 numbers")
            point_rows.append((*values[:6], int(values[6])))
    cameras: dict[str, dict] = {}
    if intrinsics is not None:
        missing = [n for n in poses["name"] if n not in intrinsics]
        if missing:
            raise ValueError(f"{path}: {len(missing)} image(s) have no intrinsics, e.g. {missing[:5]}")
        cameras = {n: dict(intrinsics[n]) for n in poses["name"]}
    points3D = pd.DataFrame(point_rows, columns=["x", "y", "z", "r", "g", "b", "track_length"])
    return NVMModel(poses, cameras, points3D)
