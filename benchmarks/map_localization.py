"""Map building and localization time per frame, and pycolmap's PnP against OpenCV's.

On a finished run's data (default ``data``, the quality profile's when ``kedro run --env quality``
wrote there): builds a map of the first ``--map-frames`` frames of the reference traversal with one
and with two worker processes (time per map frame, and the ratio), localizes every ``--stride``-th
test frame of the day control and of the night traversal (night with the ``sift_dark`` features,
so that both easy and hard correspondence sets are timed) inside that stretch, and on exactly the
same 2-D–3-D correspondences of every query compares:

* ``pycolmap.estimate_and_refine_absolute_pose`` (LO-RANSAC, P3P, then non-linear refinement), and
* ``cv2.solvePnPRansac`` (P3P inside RANSAC with the same 12 px threshold and confidence) followed
  by ``cv2.solvePnPRefineLM`` on its inliers,

as accuracy (median error, share within (0.25 m, 2 deg)) and time (ms per query), side by side.
Writes benchmarks/results/map_localization.json.

    python benchmarks/map_localization.py [--data data] [--map-frames 150] [--stride 2]
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from night_pipeline.frames import read_frame
from night_pipeline.geometry import quaternion_to_rotation, rotation_angle_deg
from night_pipeline.mapping import localize as loc
from night_pipeline.mapping.features import extract
from night_pipeline.mapping.sfm_map import SfMMap, build_map, map_cameras
from night_pipeline.pairing.retrieval import global_descriptor

RESULT = Path(__file__).resolve().parent / "results" / "map_localization.json"


def _errors(pose, truth) -> tuple[float, float]:
    if pose is None:
        return float("inf"), float("inf")
    centre, rotation = pose
    t = float(np.linalg.norm(centre - truth[:3]))
    return t, rotation_angle_deg(rotation, quaternion_to_rotation(truth[3:]))


def _pycolmap(p2d, p3d, sfm):
    r = loc.estimate_pose(p2d, p3d, sfm, min_matches=4, min_inliers=4)
    if r.status != "localized":
        return None
    return np.array(r.pose[:3]), quaternion_to_rotation(np.array(r.pose[3:]))


def _opencv(p2d, p3d, sfm):
    if len(p2d) < 4:
        return None
    K = sfm.intrinsics.matrix
    # COLMAP pixel coordinates -> OpenCV's (the map's intrinsics use COLMAP's origin as well)
    pts = np.ascontiguousarray(p2d, np.float64)
    ok, rvec, tvec, inliers = cv2.solvePnPRansac(
        np.ascontiguousarray(p3d, np.float64),
        pts,
        K,
        None,
        iterationsCount=10000,
        reprojectionError=12.0,
        confidence=0.99999,
        flags=cv2.SOLVEPNP_P3P,
    )
    if not ok or inliers is None or len(inliers) < 4:
        return None
    idx = inliers[:, 0]
    rvec, tvec = cv2.solvePnPRefineLM(p3d[idx], pts[idx], K, None, rvec, tvec)
    R_cw = cv2.Rodrigues(rvec)[0]
    return (-R_cw.T @ tvec.ravel()), R_cw.T


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default="data")
    ap.add_argument("--map-frames", type=int, default=150)
    ap.add_argument("--stride", type=int, default=2)
    ap.add_argument("--k", type=int, default=5)
    args = ap.parse_args()
    data = Path(args.data)
    raw = data / "01_raw" / "synthetic_drive"
    frame_index = pd.read_parquet(data / "02_intermediate" / "frame_index.parquet")
    split = pd.read_parquet(data / "03_primary" / "data_split.parquet")
    cameras = json.loads((raw / "cameras.json").read_text())
    ref = frame_index[frame_index["traversal"] == "day_1"].sort_values("frame_id").head(args.map_frames)
    intrinsics = map_cameras(ref, cameras, "day_1")

    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for workers in (1, 2):
            out = Path(tmp) / f"map_{workers}"
            t0 = time.perf_counter()
            stats = build_map(ref, raw, intrinsics, out, workers=workers, progress=False, name="day_1")
            runs[workers] = {"seconds": time.perf_counter() - t0, "stats": stats}
        sfm = SfMMap(Path(tmp) / "map_2")
        lo, hi = ref["x"].min() + 5, ref["x"].max() - 5  # queries inside the mapped stretch
        test = set(split.loc[split["split"] == "test", "frame_id"])
        queries = []
        for trav, conf in (("day_2", "sift"), ("night_1", "sift_dark")):
            rows = (
                frame_index[
                    (frame_index["traversal"] == trav)
                    & frame_index["frame_id"].isin(test)
                    & frame_index["x"].between(lo, hi)
                ]
                .sort_values("frame_id")
                .iloc[:: args.stride]
            )
            queries += [(trav, conf, r) for r in rows.itertuples(index=False)]
        per_query, records = [], []
        for trav, conf, r in queries:
            image = read_frame(raw / r.path)
            t0 = time.perf_counter()
            feats = extract(image, conf)
            frames = loc.retrieve(sfm, global_descriptor(image), args.k)
            p2d, p3d = loc.matches_2d3d(feats, sfm, frames)
            t_match = time.perf_counter() - t0
            truth = np.array([r.x, r.y, r.z, r.qw, r.qx, r.qy, r.qz])
            row = {"traversal": trav, "matches_2d3d": len(p2d), "features_retrieval_matching_s": t_match}
            for name, fn in (("pycolmap", _pycolmap), ("opencv", _opencv)):
                t0 = time.perf_counter()
                pose = fn(p2d, p3d, sfm)
                row[f"{name}_s"] = time.perf_counter() - t0
                row[f"{name}_t"], row[f"{name}_r"] = _errors(pose, truth)
            per_query.append(row)
        table = pd.DataFrame(per_query)
    for trav, g in table.groupby("traversal"):
        rec = {
            "traversal": trav,
            "queries": int(len(g)),
            "median_2d3d_matches": float(g["matches_2d3d"].median()),
            "features_retrieval_matching_ms_per_query": round(
                1000 * g["features_retrieval_matching_s"].mean(), 1
            ),
        }
        for name in ("pycolmap", "opencv"):
            ok = (g[f"{name}_t"] <= 0.25) & (g[f"{name}_r"] <= 2.0)
            rec[f"{name}_ms_per_query"] = round(1000 * g[f"{name}_s"].mean(), 2)
            rec[f"{name}_median_translation_m"] = float(g[f"{name}_t"].median())
            rec[f"{name}_median_rotation_deg"] = float(g[f"{name}_r"].median())
            rec[f"{name}_within_0.25m_2deg"] = round(float(ok.mean()), 4)
        rec["opencv_over_pycolmap_time"] = round(rec["opencv_ms_per_query"] / rec["pycolmap_ms_per_query"], 2)
        records.append(rec)
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], check=False, capture_output=True, text=True
    ).stdout.strip()
    result = {
        "machine": f"{platform.machine()}, {len(__import__('os').sched_getaffinity(0))} cores",
        "commit": commit,
        "data": str(data),
        "map_frames": int(len(ref)),
        "map": runs[2]["stats"],
        "map_seconds_per_frame": {f"{w}_workers": round(runs[w]["seconds"] / len(ref), 3) for w in runs},
        "map_speedup_2_workers": round(runs[1]["seconds"] / runs[2]["seconds"], 2),
        "localization": records,
    }
    RESULT.write_text(json.dumps(result, indent=1))
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
