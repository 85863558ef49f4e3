"""Pairing throughput (night frames per second) and its growth with the number of frames.

1. Verification throughput at 2448x2048 (the thesis camera) and 640x512: the ``pairing``
   domain code on ``--night`` night frames of the default synthetic drive (upscaled for the
   large size), against the conventional baseline in the same run: ORB + RANSAC verification
   of *every* GPS candidate within the radius, keeping the most inliers.
2. Growth from 1,000 to 14,000 night frames (as many day frames; synthetic metadata along a
   straight 1 m-spaced route, images reused from a pool, 160x128 so the run stays short):
   the whole pairing against a brute-force candidate search (distances from each night fix to
   every day fix) in the same run; the log-log slope of time over frames is ~1 for linear and
   ~2 for quadratic growth.

Images are held decoded in memory (decoding is measured by the ingestion benchmark). Prints a
table and writes benchmarks/results/pairing_throughput.json.

    nice -n 10 python benchmarks/pairing_throughput.py [--night 20] [--sizes 1000 3500 14000]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from night_pipeline.pairing.candidates import GpsIndex
from night_pipeline.pairing.features import extract
from night_pipeline.pairing.pairing import PairingConfig, _gps_xy, gps_origin, pair_frames
from night_pipeline.pairing.verify import verify_pair

ROOT = Path(__file__).resolve().parents[1]
DRIVE = ROOT / "data" / "01_raw" / "synthetic_drive"
RESULT = ROOT / "benchmarks" / "results" / "pairing_throughput.json"


def _drive_frames() -> tuple[pd.DataFrame, pd.DataFrame, str]:
    """Night and day rows shaped like the frame index, from the default drive's metadata."""
    tables = {t: pd.read_csv(DRIVE / t / "metadata.csv") for t in ("day_1", "night_1")}
    for t in tables.values():
        t["path"] = t["file"]
        t["gps_valid"] = True
        t["seq"] = np.arange(len(t))
    return tables["night_1"], tables["day_1"], "default synthetic drive"


def _loader(size: tuple[int, int]):
    cache: dict[str, np.ndarray] = {}

    def load(path: str) -> np.ndarray:
        if path not in cache:
            img = cv2.imread(str(DRIVE / path), cv2.IMREAD_UNCHANGED)
            cache[path] = cv2.resize(img, size, interpolation=cv2.INTER_LINEAR)
        return cache[path]

    return load


def exhaustive(night: pd.DataFrame, day: pd.DataFrame, load, config: PairingConfig) -> int:
    """The baseline: verify every GPS candidate, keep the most inliers."""
    feats: dict[int, object] = {}
    origin = gps_origin(day)
    index = GpsIndex(_gps_xy(day, origin), day["heading_deg"].to_numpy(float))
    xy = _gps_xy(night, origin)
    kw = {"n_features": config.n_features, "max_side": config.max_side, "clahe_clip": config.clahe_clip}
    for i, row in enumerate(night.itertuples(index=False)):
        nf = extract(load(row.path), **kw)
        cand, _ = index.candidates(xy[i], row.heading_deg, radius_m=config.radius_m,
                                   max_candidates=config.max_candidates,
                                   max_heading_diff_deg=config.max_heading_diff_deg)
        best = -1
        for j in cand:
            if j not in feats:
                feats[j] = extract(load(day.at[int(j), "path"]), **kw)
            v = verify_pair(nf, feats[j], ratio=config.ratio, ransac_px=config.ransac_px)
            best = max(best, v.inliers)
    return len(night)


def throughput(n_night: int, size: tuple[int, int]) -> dict:
    night, day, source = _drive_frames()
    night = night.iloc[40: 40 + n_night].reset_index(drop=True)
    config = PairingConfig()
    load = _loader(size)
    for p in list(night["path"]) + list(day["path"]):
        load(p)  # decode and resize up front: not timed
    t = time.perf_counter()
    pairs = pair_frames(night, day, load, config, progress=False)
    pipe = time.perf_counter() - t
    t = time.perf_counter()
    exhaustive(night, day, load, config)
    base = time.perf_counter() - t
    return {"size": f"{size[0]}x{size[1]}", "night_frames": n_night, "day_frames": len(day), "source": source,
            "pipeline_s": pipe, "pipeline_fps": n_night / pipe, "exhaustive_s": base,
            "exhaustive_fps": n_night / base, "speedup_vs_exhaustive": base / pipe,
            "verified": int((pairs["status"] == "verified").sum())}


def synthetic_route(n: int, pool: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``n`` day and ``n`` night frames 1 m apart on a straight route, GPS noise 3 m."""
    rng = np.random.default_rng(n)
    north = np.arange(n, dtype=float)
    lat0, lon0 = 44.3, -96.8

    def table(name, offset, noise):
        y = north + offset + rng.normal(0, noise, n)
        x = rng.normal(0, noise, n)
        lat = lat0 + np.degrees(y / 6_378_137.0)
        lon = lon0 + np.degrees(x / (6_378_137.0 * np.cos(np.radians(lat0))))
        return pd.DataFrame({"frame_id": [f"{name}_{i:06d}" for i in range(n)],
                             "path": [f"{name}/cam0/{name}_{i % pool:05d}.png" for i in range(n)],
                             "latitude": lat, "longitude": lon, "heading_deg": 0.0, "gps_valid": True,
                             "camera": "cam0", "seq": np.arange(n)})

    return table("night_1", 0.5, 3.0), table("day_1", 0.0, 3.0)


def brute_force_candidates(night: pd.DataFrame, day: pd.DataFrame, radius: float) -> int:
    """The growth baseline: every night fix against every day fix (no spatial index)."""
    origin = gps_origin(day)
    dxy, nxy = _gps_xy(day, origin), _gps_xy(night, origin)
    found = 0
    for p in nxy:
        found += int((np.linalg.norm(dxy - p, axis=1) <= radius).sum())
    return found


def growth(sizes: list[int]) -> dict:
    config = PairingConfig(n_features=500)
    pool = 40
    load = _loader((160, 128))
    # images: the first frames of the drive, reused by path
    rows = []
    for n in sizes:
        night, day = synthetic_route(n, pool)
        for p in set(night["path"]) | set(day["path"]):
            load(p)
        t = time.perf_counter()
        pair_frames(night, day, load, config, progress=False)
        pipe = time.perf_counter() - t
        t = time.perf_counter()
        brute_force_candidates(night, day, config.radius_m)
        base = time.perf_counter() - t
        rows.append({"night_frames": n, "pipeline_s": pipe, "pipeline_fps": n / pipe,
                     "brute_force_candidates_s": base})
        print(f"  growth {n:6d} night frames: pipeline {pipe:7.1f} s, brute-force candidates {base:6.2f} s",
              flush=True)
    n = np.log([r["night_frames"] for r in rows])
    slope = float(np.polyfit(n, np.log([r["pipeline_s"] for r in rows]), 1)[0])
    base_slope = float(np.polyfit(n, np.log([r["brute_force_candidates_s"] for r in rows]), 1)[0])
    return {"image_size": "160x128", "rows": rows, "pipeline_loglog_slope": slope,
            "brute_force_loglog_slope": base_slope,
            "time_per_frame_ratio_last_to_first": (rows[-1]["pipeline_s"] / rows[-1]["night_frames"])
            / (rows[0]["pipeline_s"] / rows[0]["night_frames"])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--night", type=int, default=20)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 3500, 14000])
    args = ap.parse_args()
    if not DRIVE.joinpath("traversals.csv").exists():
        raise SystemExit(f"{DRIVE} is missing: run `kedro run --pipeline synthetic` first")
    cv2.setNumThreads(1)
    result = {"cpu_count": os.cpu_count(), "opencv_threads": 1, "throughput": [], "growth": None}
    for size in ((640, 512), (2448, 2048)):
        r = throughput(args.night, size)
        result["throughput"].append(r)
        print(f"{r['size']:>10s}: pipeline {r['pipeline_fps']:6.2f} night frames/s, exhaustive verification "
              f"{r['exhaustive_fps']:6.2f} /s, speed-up {r['speedup_vs_exhaustive']:.1f}x", flush=True)
    result["growth"] = growth(args.sizes)
    g = result["growth"]
    print(f"{'night frames':>12s} {'pipeline s':>11s} {'frames/s':>9s} {'brute-force s':>14s}")
    for r in g["rows"]:
        print(f"{r['night_frames']:12d} {r['pipeline_s']:11.1f} {r['pipeline_fps']:9.1f} "
              f"{r['brute_force_candidates_s']:14.2f}")
    print(f"log-log slope: pipeline {g['pipeline_loglog_slope']:.2f} (1 = linear), brute-force candidate "
          f"search {g['brute_force_loglog_slope']:.2f}; time per frame "
          f"{g['time_per_frame_ratio_last_to_first']:.2f}x "
          f"from {g['rows'][0]['night_frames']} to {g['rows'][-1]['night_frames']}")
    result["load_average_at_end"] = os.getloadavg()
    RESULT.parent.mkdir(parents=True, exist_ok=True)
    RESULT.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
