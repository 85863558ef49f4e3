"""Ingestion throughput and memory on large BMP frames, against a bare loop.

Generates ``--frames`` grayscale BMP frames of ``--width`` x ``--height`` (default: 1,000 of
2448x2048, the thesis camera; about 5 GB) in a temporary folder under /tmp, then measures,
each in its own process (so peak memory is per run):

* ``bare loop``: read, sha256, decode, mean luminance and Laplacian variance with the same
  OpenCV calls, frame by frame, no pipeline code at all (the baseline), on one core;
* the ``ingestion`` nodes (listing, streaming inspection, validation, index) with 1 worker on one
  core, and with 2 workers on every core;
* for information, the bare loop on every core with OpenCV's own threads (what 2 workers must beat
  to be worth having);
* the pipeline with 2 workers on the first ``--small`` frames, for the memory growth.

"One worker" is one core running one OpenCV thread (CPU affinity and ``cv2.setNumThreads(1)``
for the bare loop and the 1-worker pipeline alike; the pipeline's pool processes run one thread
each by themselves). Rounds rotate the order of the runs, so no run is always first.

Frames were just written, so every run reads them from the page cache alike. Prints a table
and writes benchmarks/results/ingestion_throughput.json; the frames are deleted afterwards.

    nice -n 10 python benchmarks/ingestion_throughput.py [--frames 1000] [--small 100]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

RESULT = Path(__file__).resolve().parent / "results" / "ingestion_throughput.json"


def generate(root: Path, n: int, width: int, height: int) -> None:
    """``n`` distinct textured grayscale BMP frames and a raw-layout metadata table."""
    rng = np.random.default_rng(0)
    base = cv2.resize(rng.integers(0, 255, (height // 16, width // 16), dtype=np.uint8), (width, height),
                      interpolation=cv2.INTER_LINEAR)
    base = cv2.add(base, rng.integers(0, 20, (height, width), dtype=np.uint8))
    folder = root / "t0" / "cam0"
    folder.mkdir(parents=True)
    rows = []
    for i in range(n):
        img = np.roll(base, 7 * i, axis=1)
        img[0, :8] = np.frombuffer(i.to_bytes(8, "little"), np.uint8)  # every frame distinct
        ok, buf = cv2.imencode(".bmp", img)
        assert ok
        rel = f"t0/cam0/t0_{i:05d}.bmp"
        (root / rel).write_bytes(buf.tobytes())
        rows.append({"frame_id": f"t0_{i:05d}", "camera": "cam0", "file": rel,
                     "timestamp": f"2020-01-01T00:{i // 600:02d}:{(i / 10) % 60:06.3f}",
                     "latitude": 44.0 + i * 1e-5, "longitude": -96.0})
    pd.DataFrame(rows).to_csv(root / "t0" / "metadata.csv", index=False)
    pd.DataFrame({"traversal": ["t0"], "condition": ["day"], "cameras": ["cam0"], "frames": [n],
                  "source": ["benchmark"]}).to_csv(root / "traversals.csv", index=False)


def bare_loop(root: Path, n: int) -> int:
    """The baseline: the same per-frame work with no pipeline around it."""
    meta = pd.read_csv(root / "t0" / "metadata.csv").iloc[:n]
    done = 0
    for rel in meta["file"]:
        data = (root / rel).read_bytes()
        digest = hashlib.sha256(data).hexdigest()
        img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
        gray = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img
        mean = cv2.mean(gray)[0] / 255.0
        sharpness = (cv2.meanStdDev(cv2.Laplacian(gray, cv2.CV_32F))[1][0, 0] / 255.0) ** 2
        _ = (img.shape, mean, sharpness, digest)
        done += 1
    return done


def pipeline(root: Path, n: int, workers: int) -> int:
    """The ingestion pipeline's nodes on the first ``n`` frames."""
    from night_pipeline.pipelines.ingestion.nodes import build_frame_index, inspect_listed_frames, list_frames

    meta = pd.read_csv(root / "t0" / "metadata.csv").iloc[:n]
    params = {"format": "raw_layout", "raw_root": str(root), "workers": workers, "chunksize": 4,
              "max_bad_fraction": 1.0, "night_luminance_threshold": 0.25}
    listing = list_frames(pd.read_csv(root / "traversals.csv"), {"t0": lambda: meta}, params)
    listing["rejected"] = [r for r in listing["rejected"] if r["reason"] != "frame_without_metadata_row"]
    index, _ = build_frame_index(inspect_listed_frames(listing, params), params)
    return len(index)


def measure(mode: str, root: Path, n: int, workers: int, one_core: bool = False) -> dict:
    """Run one measurement in a fresh interpreter; returns its timing and peak memory."""
    cmd = [sys.executable, __file__, "--measure", mode, "--root", str(root), "--n", str(n),
           "--workers", str(workers)] + (["--one-core"] if one_core else [])
    env = {**os.environ, "TQDM_DISABLE": "1"}
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _cpu() -> float:
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _child(mode: str, root: Path, n: int, workers: int, one_core: bool) -> None:
    if one_core:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        cv2.setNumThreads(1)
    if mode == "pipeline":
        import night_pipeline.pipelines.ingestion.nodes  # noqa: F401  (imports are not timed)
    cpu0, t0 = _cpu(), time.perf_counter()
    done = bare_loop(root, n) if mode == "bare" else pipeline(root, n, workers)
    seconds, cpu = time.perf_counter() - t0, _cpu() - cpu0
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(json.dumps({"frames": done, "seconds": seconds, "fps": done / seconds, "cpu_s": cpu,
                      "peak_rss_mb_main": own, "peak_rss_mb_worker": kids,
                      "peak_rss_mb_total": own + workers * kids if mode != "bare" and workers > 1 else own}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--small", type=int, default=100)
    ap.add_argument("--width", type=int, default=2448)
    ap.add_argument("--height", type=int, default=2048)
    ap.add_argument("--measure", choices=["bare", "pipeline"])
    ap.add_argument("--root", type=Path)
    ap.add_argument("--n", type=int)
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds of the throughput runs")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--one-core", action="store_true", help="(child) one core, one OpenCV thread")
    args = ap.parse_args()
    if args.measure:
        _child(args.measure, args.root, args.n, args.workers, args.one_core)
        return
    root = Path(tempfile.mkdtemp(prefix="ingest_bench_", dir="/tmp"))
    try:
        t = time.perf_counter()
        generate(root, args.frames, args.width, args.height)
        print(f"generated {args.frames} frames of {args.width}x{args.height} BMP "
              f"in {time.perf_counter() - t:.0f} s", flush=True)
        # throughput: every contender on all the frames once per round, in an order rotated each
        # round, so a change of load on the shared machine hits them alike
        modes = {"bare_loop": ("bare", 1, True), "pipeline_1_worker": ("pipeline", 1, True),
                 "pipeline_2_workers": ("pipeline", 2, False),
                 "bare_loop_opencv_threads": ("bare", 1, False)}
        totals = {name: {"frames": 0, "seconds": 0.0, "cpu_s": 0.0} for name in modes}
        names = list(modes)
        for r in range(args.rounds):
            for name in names[r % len(names):] + names[:r % len(names)]:
                mode, workers, one_core = modes[name]
                m = measure(mode, root, args.frames, workers, one_core=one_core)
                for k in totals[name]:
                    totals[name][k] += m[k]
            print(f"round {r + 1}/{args.rounds} done", flush=True)
        for t in totals.values():
            t["fps"] = t["frames"] / t["seconds"]
            t["cpu_s_per_frame"] = t["cpu_s"] / t["frames"]
        # memory: the pipeline with 2 workers over all frames and over the first --small
        memory = {"all_frames": measure("pipeline", root, args.frames, 2),
                  "small": measure("pipeline", root, args.small, 2)}
    finally:
        shutil.rmtree(root, ignore_errors=True)
    base = totals["bare_loop"]
    big, small = memory["all_frames"], memory["small"]
    result = {
        "frames": args.frames, "small_frames": args.small, "size": f"{args.width}x{args.height}",
        "format": "bmp", "rounds": args.rounds, "cpu_count": os.cpu_count(),
        "load_average_at_end": os.getloadavg(), "python": platform.python_version(),
        "throughput": totals, "memory_runs": memory,
        "ratio_1_worker_to_bare": totals["pipeline_1_worker"]["fps"] / base["fps"],
        "ratio_2_workers_to_bare": totals["pipeline_2_workers"]["fps"] / base["fps"],
        "ratio_2_workers_to_bare_opencv_threads":
            totals["pipeline_2_workers"]["fps"] / totals["bare_loop_opencv_threads"]["fps"],
        "cpu_efficiency_1_worker": base["cpu_s_per_frame"] / totals["pipeline_1_worker"]["cpu_s_per_frame"],
        "cpu_efficiency_2_workers": base["cpu_s_per_frame"] / totals["pipeline_2_workers"]["cpu_s_per_frame"],
        "memory_ratio_total_big_to_small": big["peak_rss_mb_total"] / small["peak_rss_mb_total"],
        "memory_ratio_main_big_to_small": big["peak_rss_mb_main"] / small["peak_rss_mb_main"],
        "targets": {"ratio_1_worker_to_bare": ">= 0.9", "ratio_2_workers_to_bare": ">= 1.7",
                    "memory_ratio_total_big_to_small": "<= 1.2"},
        "note": "wall-clock ratios need free cores; cpu_efficiency (bare CPU-seconds per frame over the "
                "pipeline's, workers included) is the per-worker throughput ratio independent of load",
    }
    runs = {**totals, f"memory_{args.frames}_frames_2_workers": big,
            f"memory_{args.small}_frames_2_workers": small}
    print(f"{'run':34s} {'frames':>7s} {'s':>8s} {'frames/s':>9s} {'peak MB (main/worker)':>22s}")
    for name, r in runs.items():
        main_mb = r.get("peak_rss_mb_main", float("nan"))
        worker_mb = r.get("peak_rss_mb_worker", float("nan"))
        print(f"{name:34s} {r['frames']:7d} {r['seconds']:8.1f} {r['fps']:9.2f} "
              f"{main_mb:10.0f} / {worker_mb:8.0f}")
    for key in ("ratio_1_worker_to_bare", "ratio_2_workers_to_bare", "ratio_2_workers_to_bare_opencv_threads",
                "cpu_efficiency_1_worker",
                "cpu_efficiency_2_workers", "memory_ratio_total_big_to_small"):
        print(f"{key:34s} {result[key]:.2f}  (target {result['targets'].get(key, '-')})")
    RESULT.parent.mkdir(parents=True, exist_ok=True)
    RESULT.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
