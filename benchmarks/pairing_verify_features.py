"""Pairing's verification per feature configuration: how many night frames each verifies, how
many of its chosen day frames are right, and its cost, against pairing's ORB on CLAHE frames (the
thesis's choice) in the same run.

On a finished run's data (``--data``: a data folder with ``02_intermediate/frame_index.parquet``
and the synthetic drive's ``truth/nearest_day.csv``, e.g. conf/base_hard's ``data/base_hard``):
every ``--stride``-th night frame is paired with the reference day traversal by the ``pairing``
pipeline's node, once per ``pairing.verify.features`` value, the rest of the parameters those of
``--env`` (conf/base merged with it); then scored as ``pairing_metrics.json`` is (the share whose
chosen day frame lies within 2 m / 10 deg of the true nearest, and the GPS-only baseline's).
Verification only checks the best-ranked candidate and its sequence neighbours (see
``night_pipeline.pairing.pairing``), so a better verifier raises the verified count, not the
ranking's choice: the right share among the verified says whether the verified pairs can be
trusted for cutting patches. Writes benchmarks/results/pairing_verify_features.json.

    python benchmarks/pairing_verify_features.py --data data/base_hard --env base_hard --stride 10
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import time
from pathlib import Path

import pandas as pd

from night_pipeline.pipelines.pairing.nodes import evaluate_pairs, pair_by_gps_only, pair_night_with_day

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "pairing_verify_features.json"


def pairing_params(env: str, raw_root: Path) -> dict:
    from kedro.config import OmegaConfigLoader

    loader = OmegaConfigLoader(str(ROOT / "conf"), base_env="base", default_run_env=env)
    params = dict(loader["parameters"]["pairing"])
    return {**params, "raw_root": str(raw_root)}


def right_among_verified(
    pairs: pd.DataFrame, truth: pd.DataFrame, frame_index: pd.DataFrame, params: dict
) -> int:
    """How many verified pairs chose a right day frame (the ones patches would be cut from)."""
    verified = pairs[pairs["status"] == "verified"]
    if verified.empty:
        return 0
    return evaluate_pairs(verified, verified, frame_index, truth, params)["truth"]["pipeline"]["correct"]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=ROOT / "data" / "base_hard")
    ap.add_argument("--env", default="base_hard")
    ap.add_argument("--stride", type=int, default=10)
    ap.add_argument("--features", nargs="+", default=["orb_clahe", "aliked_nn_fast", "aliked_lightglue"])
    ap.add_argument("--out", type=Path, default=RESULT)
    args = ap.parse_args(argv)
    raw = args.data / "01_raw" / "synthetic_drive"
    frame_index = pd.read_parquet(args.data / "02_intermediate" / "frame_index.parquet")
    truth = pd.read_csv(raw / "truth" / "nearest_day.csv")
    night = frame_index[frame_index["condition"] == "night"].sort_values(["traversal", "seq"])
    kept = set(night["frame_id"].iloc[:: args.stride])
    subset = frame_index[(frame_index["condition"] != "night") | frame_index["frame_id"].isin(kept)]
    base = pairing_params(args.env, raw)
    baseline = pair_by_gps_only(subset, base)
    rows = {}
    for features in args.features:
        params = {**base, "verify": {**base.get("verify", {}), "features": features}}
        cpu, wall = time.process_time(), time.perf_counter()
        pairs = pair_night_with_day(subset, params)
        cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
        metrics = evaluate_pairs(pairs, baseline, subset, truth, params)
        rows[features] = {
            "night_frames": metrics["night_frames"],
            "status": metrics["status"],
            "median_inliers_verified": metrics["median_inliers_verified"],
            "right_share": metrics["truth"]["pipeline"]["share"],
            "gps_baseline_right_share": metrics["truth"]["gps_baseline"]["share"],
            "right_of_verified": right_among_verified(pairs, truth, subset, params),
            "wall_s_per_night_frame": round(wall / len(pairs), 3),
            "cpu_s_per_night_frame": round(cpu / len(pairs), 3),
        }
        print(features, json.dumps(rows[features]), flush=True)
    orb = rows.get("orb_clahe")
    for r in rows.values():
        r["cpu_ratio_to_orb_clahe"] = (
            round(r["cpu_s_per_night_frame"] / orb["cpu_s_per_night_frame"], 2) if orb else None
        )
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True
    )
    result = {
        "command": f"python benchmarks/pairing_verify_features.py --data {args.data} --env {args.env} "
        f"--stride {args.stride} --features {' '.join(args.features)}",
        "commit": commit.stdout.strip(),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores",
        "note": "cpu_s counts this process only (pairing runs in it; torch threads included)",
        "configurations": rows,
    }
    args.out.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
