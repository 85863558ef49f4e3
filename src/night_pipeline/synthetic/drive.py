"""Traversals of the synthetic drive: frame timing, ground-truth poses, GPS fixes, and the
true nearest day frame of every night frame.
"""

from __future__ import annotations

from datetime import datetime, timedelta

import numpy as np
import pandas as pd

from night_pipeline.geometry import (
    Pose,
    camera_rotation,
    enu_to_geodetic,
    quaternion_to_rotation,
    rotation_angle_deg,
    rotation_to_quaternion,
)
from night_pipeline.synthetic.world import World

METADATA_COLUMNS = [
    "frame_id", "camera", "file", "timestamp", "latitude", "longitude", "altitude",
    "heading_deg", "x", "y", "z", "qw", "qx", "qy", "qz",
]


def plan_traversal(
    world: World, trav: dict, rig: dict, image_ext: str, rng: np.random.Generator
) -> pd.DataFrame:
    """Frame table of one traversal: one row per frame with its file, time, GPS and true pose;
    ``rig``: the ``camera`` and ``gps`` blocks of the synthetic parameters.

    Frame times jitter around ``frame_interval_s`` and the speed drifts slowly, so frames of
    different traversals never line up; the lateral position weaves a little inside the lane.
    A traversal drives ``lateral_offset_m`` aside from the right lane's centre (a lane: about 3 m)
    and looks ``heading_offset_deg`` off the road's direction (0 and 0: the default drive).
    """
    camera, gps = rig["camera"], rig["gps"]
    name, cam = trav["name"], camera["name"]
    interval, speed = float(trav["frame_interval_s"]), float(trav["speed_mps"])
    s = float(trav.get("start_offset_m", 0.0))
    t = 0.0
    length = world.length_m
    phase = rng.uniform(0, 2 * np.pi)
    rows = []
    lane_centre = -world.lane_width / 2 + float(trav.get("lateral_offset_m", 0.0))
    heading_offset = np.radians(float(trav.get("heading_offset_deg", 0.0)))  # its own heading
    start = datetime.fromisoformat(str(trav.get("start_time", "2019-03-25T14:00:00")))
    gps_sigma = float(gps.get("noise_m", 3.0))
    rho = float(gps.get("noise_correlation", 0.9))
    err = rng.normal(0, gps_sigma, 2)
    i = 0
    while s <= length:
        weave = 0.15 * np.sin(s / 23.0 + phase)
        ground, heading = world.route.at(s, lane_centre + weave)
        yaw = float(heading) + np.radians(rng.normal(0, 0.4)) + 0.15 * np.cos(s / 23.0 + phase) / 23.0
        yaw += heading_offset
        pitch = np.radians(float(camera.get("pitch_deg", -2.0)) + rng.normal(0, 0.3))
        roll = np.radians(rng.normal(0, 0.3))
        centre = ground + np.array([0.0, 0.0, float(camera.get("height_m", 1.4))])
        rot = camera_rotation(yaw, pitch, roll)
        q = rotation_to_quaternion(rot)
        # GPS error is correlated in time, as a real receiver's is (AR(1), stationary sigma)
        err = rho * err + np.sqrt(1 - rho ** 2) * rng.normal(0, gps_sigma, 2)
        lat, lon = enu_to_geodetic(centre[0] + err[0], centre[1] + err[1],
                                   float(gps["origin_lat"]), float(gps["origin_lon"]))
        compass = (90.0 - np.degrees(yaw) + rng.normal(0, float(gps.get("heading_noise_deg", 3.0))))
        frame_id = f"{name}_{i:05d}"
        rows.append({
            "frame_id": frame_id, "camera": cam, "file": f"{name}/{cam}/{frame_id}.{image_ext}",
            "timestamp": (start + timedelta(seconds=t)).isoformat(timespec="milliseconds"),
            "latitude": float(lat), "longitude": float(lon),
            "altitude": float(gps.get("origin_alt", 500.0) + centre[2] + rng.normal(0, 1.0)),
            "heading_deg": float(compass % 360.0),
            "x": centre[0], "y": centre[1], "z": centre[2],
            "qw": q[0], "qx": q[1], "qy": q[2], "qz": q[3],
        })
        dt = interval * (1.0 + rng.uniform(-0.08, 0.08))
        v = speed * (1.0 + 0.06 * np.sin(t / 7.0 + phase))
        t += dt
        s += v * dt
        i += 1
    return pd.DataFrame(rows, columns=METADATA_COLUMNS)


def pose_of(row) -> Pose:
    """The ground-truth pose of a metadata row (a mapping with x, y, z, qw, qx, qy, qz)."""
    return Pose(np.array([row["x"], row["y"], row["z"]], float),
                quaternion_to_rotation([row["qw"], row["qx"], row["qy"], row["qz"]]))


def nearest_day_truth(metadata: dict[str, pd.DataFrame], conditions: dict[str, str]) -> pd.DataFrame:
    """For every night frame, the frame of each day traversal nearest in 3-D, with its
    distance (m) and viewing-angle difference (degrees)."""
    days = [t for t, c in conditions.items() if c == "day"]
    rows = []
    for trav, cond in conditions.items():
        if cond != "night":
            continue
        night = metadata[trav]
        for day in days:
            ref = metadata[day]
            ref_xyz = ref[["x", "y", "z"]].to_numpy()
            for row in night.itertuples(index=False):
                d = np.linalg.norm(ref_xyz - [row.x, row.y, row.z], axis=1)
                j = int(np.argmin(d))
                r = ref.iloc[j]
                angle = rotation_angle_deg(quaternion_to_rotation([row.qw, row.qx, row.qy, row.qz]),
                                           quaternion_to_rotation([r.qw, r.qx, r.qy, r.qz]))
                rows.append({"night_traversal": trav, "night_frame_id": row.frame_id,
                             "day_traversal": day, "day_frame_id": r.frame_id,
                             "distance_m": float(d[j]), "angle_deg": angle})
    return pd.DataFrame(rows, columns=["night_traversal", "night_frame_id", "day_traversal",
                                       "day_frame_id", "distance_m", "angle_deg"])
