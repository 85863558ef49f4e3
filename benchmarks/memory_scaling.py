"""Peak memory of ingestion + masking + patches when the synthetic drive grows 10x.

Frames and masks are read as lazy partitions and streamed, so the peak resident memory of one
``kedro run --pipelines ingestion,masking,patches`` should hardly grow with the number of
frames. This script renders two synthetic drives (baseline: ~200 frames; scaled: ~2,000 frames,
both 320x256 to keep the benchmark short), prepares the inputs masking and patches read, then
runs the three pipelines in a fresh process per drive while sampling the resident memory of that
process and all its children every 20 ms. It prints a table and writes
``benchmarks/results/memory_scaling.json`` with the ratio scaled/baseline (target: <= 1.2).

Inputs of masking and patches that come from other stages are made the cheap way, as the
demo's ``segmentation.source: ground_truth`` does: ``annotations`` and ``data_split`` by the
annotation pipeline's ``import_annotations`` and ``split_frames_by_place`` nodes, ``instances`` from the
ground-truth annotations, and ``frame_pairs`` from the synthetic drive's true nearest day frame
(identity homography, status ``verified``) instead of running the pairing pipeline.

    python benchmarks/memory_scaling.py            # both drives (about 10 min on 2 cores)
    python benchmarks/memory_scaling.py --frames 200 400   # other sizes
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import psutil
import yaml

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "memory_scaling.json"
TRAVERSALS = 3
WIDTH, HEIGHT = 320, 256


def make_project(dest: Path, frames: int) -> Path:
    """A copy of the project with a ``bench`` environment rendering about ``frames`` frames."""
    dest.mkdir(parents=True)
    shutil.copy(ROOT / "pyproject.toml", dest)
    if (ROOT / ".telemetry").exists():
        shutil.copy(ROOT / ".telemetry", dest)
    shutil.copytree(ROOT / "conf", dest / "conf", ignore=shutil.ignore_patterns("local"))
    (dest / "conf" / "local").mkdir()
    (dest / "src").mkdir()
    bench = dest / "conf" / "bench"
    bench.mkdir()
    (bench / "globals.yml").write_text("data_root: data/bench\nraw_root: data/bench/01_raw/synthetic_drive\n")
    # base frame spacing is about 1 m per traversal: the route length sets the frame count
    route = frames / TRAVERSALS
    synthetic = {"synthetic": {"image": {"width": WIDTH, "height": HEIGHT},
                               "world": {"route_length_m": float(route), "texture_px_per_m": 20.0}}}
    (bench / "parameters_synthetic.yml").write_text(yaml.safe_dump(synthetic))
    return dest


def kedro(project: Path, *args: str) -> None:
    cmd = [sys.executable, "-m", "kedro", "run", "--env", "bench", "--runner", "SequentialRunner", *args]
    env = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"}
    done = subprocess.run(cmd, cwd=project, env=env, capture_output=True, text=True, check=False)
    if done.returncode:
        raise RuntimeError(f"{' '.join(args)} failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}")


def prepare_inputs(project: Path) -> dict:
    """instances (ground truth) and frame_pairs (true nearest day frames) in the bench catalog."""
    import pandas as pd

    data = project / "data" / "bench"
    annotations = json.loads((data / "03_primary" / "annotations.json").read_text())
    from night_pipeline.segmentation.steps import ground_truth_instances

    instances = ground_truth_instances(annotations)
    (data / "07_model_output").mkdir(parents=True, exist_ok=True)
    instances.to_parquet(data / "07_model_output" / "instances.parquet")
    index = pd.read_parquet(data / "02_intermediate" / "frame_index.parquet")
    truth = pd.read_csv(data / "01_raw" / "synthetic_drive" / "truth" / "nearest_day.csv")
    known = set(index["frame_id"])
    truth = truth[truth["night_frame_id"].isin(known)]
    # the reference day traversal only, as pairing does
    reference = sorted(index.loc[index["condition"] == "day", "traversal"].unique())[0]
    truth = truth[truth["day_traversal"] == reference]
    truth = truth[truth["day_frame_id"].isin(known)]
    pairs = pd.DataFrame({
        "night_frame_id": truth["night_frame_id"].astype(str),
        "day_frame_id": truth["day_frame_id"].astype(str),
        "gps_distance_m": truth["distance_m"].astype(float),
        "inliers": 100,
        "homography": [[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]] * len(truth),
        "status": "verified",
    })
    (data / "03_primary").mkdir(parents=True, exist_ok=True)
    pairs.to_parquet(data / "03_primary" / "frame_pairs.parquet")
    return {"frames": int(len(index)), "instances": int(len(instances)), "pairs": int(len(pairs))}


def tree_rss(proc: psutil.Process) -> int:
    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.Error:
            pass
    return total


def measured_run(project: Path, pipelines: str) -> dict:
    """Run the pipelines in a fresh process; peak RSS of its process tree, sampled every 20 ms."""
    cmd = [sys.executable, "-m", "kedro", "run", "--env", "bench", "--runner", "SequentialRunner",
           "--pipelines", pipelines]
    env = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"}
    t0 = time.perf_counter()
    child = subprocess.Popen(cmd, cwd=project, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True)
    proc = psutil.Process(child.pid)
    peak = [0]
    stop = threading.Event()

    def sample():
        while not stop.is_set():
            try:
                peak[0] = max(peak[0], tree_rss(proc))
            except psutil.Error:
                pass
            stop.wait(0.02)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    _, err = child.communicate()
    stop.set()
    sampler.join()
    if child.returncode:
        raise RuntimeError(f"{pipelines} failed:\n{err[-3000:]}")
    timings = project / "data" / "bench" / "08_reporting" / "run_timings.csv"
    import pandas as pd

    nodes = pd.read_csv(timings) if timings.is_file() else pd.DataFrame()
    per_stage = {}
    if len(nodes):
        per_stage = {
            stage: {"peak_rss_mb": float(g["peak_rss_mb"].max()), "wall_s": float(g["wall_s"].sum())}
            for stage, g in nodes.groupby("pipeline")
        }
    return {"peak_rss_mb": peak[0] / 2**20, "wall_s": time.perf_counter() - t0, "stages": per_stage}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, nargs=2, default=[200, 2000], metavar=("BASELINE", "SCALED"))
    parser.add_argument("--keep", action="store_true", help="keep the temporary projects")
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="memory_scaling_"))
    rows = []
    try:
        for frames in args.frames:
            project = make_project(work / f"drive_{frames}", frames)
            t0 = time.perf_counter()
            kedro(project, "--pipelines", "synthetic")
            kedro(project, "--pipelines", "ingestion")
            kedro(project, "--nodes", "import_annotations,split_frames_by_place")
            counts = prepare_inputs(project)
            prep_s = time.perf_counter() - t0
            result = measured_run(project, "ingestion,masking,patches")
            rows.append({"target_frames": frames, **counts, "prepare_s": round(prep_s, 1),
                         "peak_rss_mb": round(result["peak_rss_mb"], 1), "wall_s": round(result["wall_s"], 1),
                         "stages": result["stages"]})
            print(f"drive of {counts['frames']} frames: peak {result['peak_rss_mb']:.0f} MiB, "
                  f"{result['wall_s']:.0f} s", flush=True)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    base, scaled = rows[0], rows[-1]
    ratio = scaled["peak_rss_mb"] / base["peak_rss_mb"]
    print()
    print(f"{'drive':>8} {'frames':>7} {'instances':>9} {'peak RSS MiB':>13} {'wall s':>7}")
    for row in rows:
        print(f"{row['target_frames']:>8} {row['frames']:>7} {row['instances']:>9} "
              f"{row['peak_rss_mb']:>13.1f} {row['wall_s']:>7.1f}")
    print(f"peak memory ratio scaled/baseline: {ratio:.3f} (target <= 1.2; frames x"
          f"{scaled['frames'] / base['frames']:.1f})")
    out = {
        "benchmark": "memory_scaling",
        "what": "peak RSS (process tree, sampled every 20 ms) of one `kedro run --pipelines "
                "ingestion,masking,patches` (SequentialRunner) per synthetic drive",
        "image": [WIDTH, HEIGHT],
        "machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]},
        "inputs": "instances from ground truth, frame_pairs from truth/nearest_day.csv, annotations and "
                  "data_split from the annotation pipeline's import_annotations and split_frames_by_place",
        "rows": rows,
        "ratio_peak_rss": round(ratio, 3),
        "target_ratio": 1.2,
        "within_target": ratio <= 1.2,
    }
    RESULT.parent.mkdir(parents=True, exist_ok=True)
    RESULT.write_text(json.dumps(out, indent=1) + "\n")
    print(f"-> {RESULT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
