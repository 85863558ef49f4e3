"""The benchmarks' pose file, as visuallocalization.net takes a submission and hloc writes one.

One line per query, ``name qw qx qy qz tx ty tz``: the quaternion (scalar first) and translation
of the *world → camera* transform, ``X_c = R(q) · X_w + t`` (COLMAP's ``cam_from_world``). The
project's pose tables hold camera → world (centre ``x, y, z`` and ``R_wc``, see
:mod:`night_pipeline.formats`); :func:`world_to_camera` and :func:`camera_to_world` convert.
A query the method could not localize has no line: the benchmark counts it as a failure, and
so does :func:`evaluate_poses`.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from night_pipeline.atomic import write_bytes
from night_pipeline.geometry import quaternion_to_rotation
from night_pipeline.localization.errors import BENCHMARK_THRESHOLDS, normalise_quaternions, share_within
from night_pipeline.mapping.evaluate import POSE, pose_error_columns

FILE_COLUMNS = ["qw", "qx", "qy", "qz", "tx", "ty", "tz"]


def _conjugate(q: np.ndarray) -> np.ndarray:
    """Quaternions of the inverse rotations, ``qw >= 0``."""
    return normalise_quaternions(np.asarray(q, float) * [1.0, -1.0, -1.0, -1.0])


def world_to_camera(poses: np.ndarray) -> np.ndarray:
    """``(N, 7)`` camera → world poses ``[x, y, z, qw, qx, qy, qz]`` to world → camera
    ``[qw, qx, qy, qz, tx, ty, tz]`` (``t = -R_cw · C``)."""
    poses = np.atleast_2d(np.asarray(poses, float))
    q_cw = _conjugate(poses[:, 3:7])
    t = np.stack([-quaternion_to_rotation(q) @ c for q, c in zip(q_cw, poses[:, :3], strict=True)])
    return np.hstack([q_cw, t.reshape(-1, 3)])


def camera_to_world(qt: np.ndarray) -> np.ndarray:
    """Inverse of :func:`world_to_camera`: ``C = -R_cw^T · t``, ``R_wc = R_cw^T``."""
    qt = np.atleast_2d(np.asarray(qt, float))
    q_cw = normalise_quaternions(qt[:, :4])
    c = np.stack([-quaternion_to_rotation(q).T @ t for q, t in zip(q_cw, qt[:, 4:7], strict=True)])
    return np.hstack([c.reshape(-1, 3), _conjugate(q_cw)])


def poses_text(poses: pd.DataFrame, name_column: str = "name", where: str = "poses file") -> str:
    """The pose file of the localized rows of a camera → world pose table (``name_column`` and
    ``x, y, z, qw, qx, qy, qz``; rows with a NaN pose are left out, as failures), in the table's
    order. Duplicate names, or names with whitespace, stop it (``where`` names the file)."""
    names = poses[name_column].astype(str)
    dup = names[names.duplicated()]
    if len(dup):
        raise ValueError(f"{where}: name(s) {sorted(set(dup))[:5]} appear more than once")
    values = poses[POSE].to_numpy(float)
    ok = np.isfinite(values).all(1)
    bad = [n for n in names[ok] if not n or any(c.isspace() for c in n)]
    if bad:
        raise ValueError(f"{where}: empty names or names with whitespace cannot be written, e.g. {bad[:3]}")
    if not ok.any():
        return ""
    # repr of a float is the shortest string that reads back to the same double
    return "".join(
        " ".join([name, *(repr(float(v)) for v in row)]) + "\n"
        for name, row in zip(names[ok], world_to_camera(values[ok]), strict=True)
    )


def write_poses(path: str | os.PathLike, poses: pd.DataFrame, name_column: str = "name") -> int:
    """Write :func:`poses_text` of ``poses`` to ``path`` (whole, or not at all); returns the
    number of lines."""
    text = poses_text(poses, name_column, where=f"poses file {path}")
    write_bytes(Path(path), text.encode())
    return text.count("\n")


def submission_files(per_frame: pd.DataFrame, name_column: str = "frame_id") -> dict[str, str]:
    """The pose file of every input and retrieval of a per-frame localization table
    (``input``, ``retrieval``, ``name_column``, predicted ``pred_x ... pred_qz``, NaN when not
    localized), keyed ``<input>/<retrieval>/poses`` with the input's name in lower-case letters,
    digits and ``_`` (``night → clahe``: ``night_clahe``)."""
    files: dict[str, str] = {}
    named: dict[str, str] = {}
    predicted = per_frame.rename(columns={f"pred_{c}": c for c in POSE})
    for (name, retrieval), group in predicted.groupby(["input", "retrieval"], sort=True):
        folder = re.sub(r"[^0-9a-z]+", "_", str(name).lower()).strip("_")
        if named.setdefault(folder, name) != name:
            raise ValueError(
                f"submission files: inputs {named[folder]!r} and {name!r} share the folder {folder!r}"
            )
        key = f"{folder}/{retrieval}/poses"
        files[key] = poses_text(group, name_column, where=f"submission file {key}.txt")
    return files


def read_poses(path: str | os.PathLike) -> pd.DataFrame:
    """A pose file as a camera → world table (``name``, ``x, y, z, qw, qx, qy, qz``), in the
    file's order. Blank lines and ``#`` comments are skipped; a malformed line or a name given
    twice raises ``ValueError`` naming the file and line."""
    names, rows, seen = [], [], {}
    for lineno, line in enumerate(Path(path).read_text().splitlines(), start=1):
        fields = line.split()
        if not fields or fields[0].startswith("#"):
            continue
        where = f"{path}:{lineno}"
        if len(fields) != 8:
            raise ValueError(f"{where}: expected 'name qw qx qy qz tx ty tz', got {len(fields)} field(s)")
        try:
            values = [float(v) for v in fields[1:]]
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        if not np.isfinite(values).all() or not np.any(values[:4]):
            raise ValueError(f"{where}: the pose must be finite with a non-zero quaternion")
        if fields[0] in seen:
            raise ValueError(f"{where}: {fields[0]!r} already given on line {seen[fields[0]]}")
        seen[fields[0]] = lineno
        names.append(fields[0])
        rows.append(values)
    poses = camera_to_world(np.array(rows)) if rows else np.empty((0, 7))
    return pd.DataFrame({"name": names, **dict(zip(POSE, poses.T, strict=True))}, columns=["name", *POSE])


def evaluate_poses(
    predicted: pd.DataFrame | str | os.PathLike,
    truth: pd.DataFrame | str | os.PathLike,
    thresholds: Sequence[Sequence[float]] = BENCHMARK_THRESHOLDS,
    name_column: str = "name",
) -> tuple[pd.DataFrame, dict]:
    """Errors of predicted poses (a pose file or table) against the truth (a pose file, or a
    camera → world table whose names are in ``name_column``, e.g. the frame table's
    ``frame_id``): one row per true query (``name``, ``localized``, ``translation_error_m``,
    ``rotation_error_deg``; a query without a prediction has infinite errors) and a summary:
    ``queries``, ``localized``, ``missing`` (failures), ``unknown`` (predicted names the truth does
    not hold, left out of the shares; none matching at all is an error) and the share within
    each threshold."""
    pred = read_poses(predicted) if not isinstance(predicted, pd.DataFrame) else predicted
    true = read_poses(truth) if not isinstance(truth, pd.DataFrame) else truth
    pred_names = pred["name"].astype(str)
    true = true.assign(name=true[name_column].astype(str))[["name", *POSE]]
    for what, names in (("prediction", pred_names), ("truth", true["name"])):
        dup = names[names.duplicated()]
        if len(dup):
            raise ValueError(f"evaluate_poses: the {what} names {sorted(set(dup))[:5]} more than once")
    no_pose = true["name"][~np.isfinite(true[POSE].to_numpy(float)).all(1)]
    if len(no_pose):
        raise ValueError(
            f"evaluate_poses: {len(no_pose)} true quer(ies) without a pose, e.g. {no_pose.tolist()[:5]}"
        )
    unknown = sorted(set(pred_names) - set(true["name"]))
    if len(pred) and len(unknown) == len(set(pred_names)):
        raise ValueError(
            f"evaluate_poses: no predicted name is in the truth (e.g. {unknown[:3]} against "
            f"{true['name'].head(3).tolist()}); do both name the images the same way?"
        )
    table = true.merge(
        pred.assign(name=pred_names)[["name", *POSE]].rename(columns={c: f"pred_{c}" for c in POSE}),
        on="name",
        how="left",
    )
    errors = pose_error_columns(table, table)
    per_query = pd.concat(
        [table[["name"]], errors.assign(localized=np.isfinite(errors["translation_error_m"]))], axis=1
    )
    localized = int(per_query["localized"].sum())
    summary = {
        "queries": int(len(per_query)),
        "localized": localized,
        "missing": int(len(per_query) - localized),
        "unknown": len(unknown),
        "unknown_names": unknown[:10],
        **share_within(per_query["translation_error_m"], per_query["rotation_error_deg"], thresholds),
    }
    return per_query, summary
