"""Pose errors: translation in metres and rotation in degrees, and the thresholds of the public
day/night localization benchmarks (share of frames within (0.25 m, 2 deg), (0.5 m, 5 deg), (5 m, 10 deg))."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pandas as pd

from night_pipeline.ingestion.sources import POSE_COLUMNS

BENCHMARK_THRESHOLDS = ((0.25, 2.0), (0.5, 5.0), (5.0, 10.0))


def normalise_quaternions(q: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(N, 4)`` (scalar first) in the hemisphere ``qw >= 0``."""
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    if np.any(norm == 0) or not np.all(np.isfinite(q)):
        raise ValueError("quaternions must be finite and non-zero")
    q = q / norm
    return np.where(q[:, :1] < 0, -q, q)


def translation_error(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Euclidean distance (metres, in the world frame's units) between ``(N, 3)`` positions."""
    return np.linalg.norm(np.atleast_2d(pred)[:, :3] - np.atleast_2d(truth)[:, :3], axis=1)


def rotation_error_deg(pred_q: np.ndarray, true_q: np.ndarray) -> np.ndarray:
    """Angle (degrees) of the rotation between ``(N, 4)`` quaternions: ``2 acos |<q1, q2>|``
    (``q`` and ``-q`` give the same error)."""
    a, b = normalise_quaternions(pred_q), normalise_quaternions(true_q)
    dot = np.clip(np.abs(np.sum(a * b, axis=1)), 0.0, 1.0)
    return np.degrees(2.0 * np.arccos(dot))


def pose_errors(pred: np.ndarray, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Translation (m) and rotation (deg) errors of ``(N, 7)`` poses ``[x, y, z, qw, qx, qy, qz]``."""
    pred, truth = np.atleast_2d(pred), np.atleast_2d(truth)
    return translation_error(pred[:, :3], truth[:, :3]), rotation_error_deg(pred[:, 3:7], truth[:, 3:7])


def threshold_label(metres: float, degrees: float) -> str:
    return f"within_{metres:g}m_{degrees:g}deg"


def share_within(
    t_err: np.ndarray, r_err: np.ndarray, thresholds: Iterable[tuple[float, float]] = BENCHMARK_THRESHOLDS
) -> dict[str, float]:
    """Share of frames whose translation AND rotation errors are within each (m, deg) threshold."""
    t_err, r_err = np.asarray(t_err, float), np.asarray(r_err, float)
    out = {}
    for m, d in thresholds:
        ok = (t_err <= m) & (r_err <= d)
        out[threshold_label(m, d)] = float(ok.mean()) if len(ok) else float("nan")
    return out


def pose_targets(records: pd.DataFrame) -> np.ndarray:
    """``(N, 7)`` float poses of ``records`` with unit quaternions, ``qw >= 0``."""
    missing = [c for c in POSE_COLUMNS if c not in records.columns]
    if missing:
        raise ValueError(f"localization: frame table lacks pose column(s) {missing}")
    poses = records[POSE_COLUMNS].to_numpy(dtype=np.float64, copy=True)
    bad = ~np.isfinite(poses).all(axis=1)
    if bad.any():
        ids = records["frame_id"].iloc[np.flatnonzero(bad)[:5]].tolist()
        raise ValueError(
            f"localization: {int(bad.sum())} frame(s) without a pose, e.g. {ids}; "
            "pose regression needs x,y,z,qw,qx,qy,qz for every train and test frame"
        )
    poses[:, 3:] = normalise_quaternions(poses[:, 3:])
    return poses
