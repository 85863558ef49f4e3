"""Camera geometry shared by every stage: poses, quaternions, pinhole projection.

Conventions (the raw-layout contract, see the README):

* world frame: local east-north-up metres (x east, y north, z up);
* camera frame: OpenCV (x right, y down, z forward);
* a pose is the camera centre ``C`` in the world and the rotation ``R_wc`` taking camera
  coordinates to world coordinates, ``X_w = R_wc @ X_c + C``; its quaternion is written
  ``qw, qx, qy, qz`` (scalar first, as Cambridge Landmarks writes it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

EARTH_RADIUS_M = 6_378_137.0


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of one camera, in pixels."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def matrix(self) -> np.ndarray:
        return np.array(
            [[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]], dtype=np.float64
        )

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float) -> Intrinsics:
        f = width / (2.0 * np.tan(np.radians(hfov_deg) / 2.0))
        return cls(width, height, f, f, width / 2.0, height / 2.0)

    def to_dict(self) -> dict:
        return {"model": "PINHOLE", "width": self.width, "height": self.height,
                "fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy}


@dataclass(frozen=True)
class Pose:
    """Camera pose: centre in the world and camera-to-world rotation."""

    centre: np.ndarray
    rotation: np.ndarray  # R_wc, 3x3

    @property
    def quaternion(self) -> np.ndarray:
        return rotation_to_quaternion(self.rotation)

    def world_to_camera(self, points_w: np.ndarray) -> np.ndarray:
        """Transform ``(N, 3)`` world points to camera coordinates."""
        return (np.asarray(points_w, dtype=np.float64) - self.centre) @ self.rotation


def rotation_to_quaternion(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion ``[w, x, y, z]`` with ``w >= 0`` for a rotation matrix."""
    m = np.asarray(rotation, dtype=np.float64)
    trace = np.trace(m)
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    q = np.asarray(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def quaternion_to_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion ``[w, x, y, z]`` (normalised first)."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def camera_rotation(heading_rad: float, pitch_rad: float = 0.0, roll_rad: float = 0.0) -> np.ndarray:
    """``R_wc`` of a camera looking along ``heading`` (radians from east, counter-clockwise).

    Positive pitch looks up; roll turns the image clockwise about the optical axis.
    """
    forward = np.array([np.cos(heading_rad) * np.cos(pitch_rad),
                        np.sin(heading_rad) * np.cos(pitch_rad),
                        np.sin(pitch_rad)])
    right = np.array([np.sin(heading_rad), -np.cos(heading_rad), 0.0])
    down = np.cross(forward, right)
    r = np.stack([right, down, forward], axis=1)
    if roll_rad:
        c, s = np.cos(roll_rad), np.sin(roll_rad)
        r = r @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return r


def project(points_w: np.ndarray, pose: Pose, intrinsics: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Project ``(N, 3)`` world points; returns pixel coordinates ``(N, 2)`` and depths ``(N,)``."""
    pc = pose.world_to_camera(np.atleast_2d(points_w))
    z = pc[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = (pc[:, :2] / z[:, None]) * [intrinsics.fx, intrinsics.fy] + [intrinsics.cx, intrinsics.cy]
    return uv, z


def rotation_angle_deg(r_a: np.ndarray, r_b: np.ndarray) -> float:
    """Angle of the relative rotation between two rotation matrices, in degrees."""
    cos = (np.trace(np.asarray(r_a).T @ np.asarray(r_b)) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def enu_to_geodetic(east: np.ndarray, north: np.ndarray, origin_lat: float, origin_lon: float):
    """Local east/north metres to latitude/longitude degrees (equirectangular, fine at km scale)."""
    lat = origin_lat + np.degrees(np.asarray(north) / EARTH_RADIUS_M)
    lon = origin_lon + np.degrees(
        np.asarray(east) / (EARTH_RADIUS_M * np.cos(np.radians(origin_lat))))
    return lat, lon


def geodetic_to_enu(lat: np.ndarray, lon: np.ndarray, origin_lat: float, origin_lon: float):
    """Inverse of :func:`enu_to_geodetic`."""
    north = np.radians(np.asarray(lat) - origin_lat) * EARTH_RADIUS_M
    east = np.radians(np.asarray(lon) - origin_lon) * EARTH_RADIUS_M * np.cos(np.radians(origin_lat))
    return east, north
