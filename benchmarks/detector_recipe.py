"""The detector's training recipe against its AP: the committed recipe and shorter ones, back to back.

Issue 32 asks for a recipe that reaches the committed night traffic-sign AP50 of conf/quality in
less CPU time. Each recipe in ``RECIPES`` is a set of ``--params`` overrides of
``segmentation.models.detector.train``; each is trained and evaluated by the pipeline itself —
``kedro run --env <env> --to-nodes detector.evaluate_segmentation_model`` in this checkout, so the
frames, split, model, evaluation and its AP are the pipeline's — with its own checkpoint folder and
no resume. The runs go one after another on the same machine (the first also renders the drive
when the checkout has none); per recipe the JSON keeps the training node's wall and CPU seconds
from the run's ``run_timings.csv`` and the evaluation's AP50 per condition and class. Writes
``benchmarks/results/detector_recipe.json``.

    python benchmarks/detector_recipe.py [--env quality] [--recipes committed,cosine_6e-4_600]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "detector_recipe.json"
ENV = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"}
TRAIN = "segmentation.models.detector.train"
# name -> overrides of the training block; "committed" is the profile's own recipe, the baseline
RECIPES: dict[str, dict[str, object]] = {
    "committed": {},
    # twice the learning rate, decayed to zero by a cosine over 600 iterations (12 epochs of 50)
    "cosine_6e-4_600": {"lr": 6.0e-4, "schedule": "cosine", "epochs": 12},
    "cosine_6e-4_800": {"lr": 6.0e-4, "schedule": "cosine", "epochs": 16},
}
NODE = "detector.train_segmentation_model"
TIMINGS = Path("08_reporting") / "run_timings.csv"


def _data_root(env: str) -> Path:
    """``globals:data_root`` of ``env`` as a session resolves it (``data`` when the globals do not say)."""
    from kedro.config import OmegaConfigLoader

    loader = OmegaConfigLoader(str(ROOT / "conf"), base_env="base", default_run_env=env)
    return ROOT / str(loader["globals"].get("data_root", "data"))


def _train_row(timings: Path) -> dict[str, str]:
    with timings.open() as fh:
        rows = [r for r in csv.DictReader(fh) if r["node"] == NODE and r["status"] == "run"]
    if not rows:
        raise SystemExit(f"{timings}: the run did not train the detector (no '{NODE}' row with status run)")
    return rows[-1]


def _ap50(metrics: dict) -> dict:
    """AP50 (bbox and segm) per condition and class, and over both conditions."""
    out = {}
    for condition, block in {"all": metrics["overall"], **metrics.get("per_condition", {})}.items():
        out[condition] = {
            kind: {"all": block[kind]["map_50"],
                   **{c: v["map_50"] for c, v in block[kind]["per_class"].items()}}
            for kind in ("bbox", "segm") if kind in block
        }
    return out


def run_recipe(name: str, env: str, data_root: Path) -> dict:
    overrides = {f"{TRAIN}.{k}": v for k, v in RECIPES[name].items()}
    checkpoints = data_root / "06_models" / "segmentation" / f"recipe_{name}"
    overrides["segmentation.checkpoint_dir"] = str(checkpoints)
    overrides["segmentation.resume"] = "false"
    params = ",".join(f"{k}={v}" for k, v in overrides.items())
    command = [sys.executable, "-m", "kedro", "run", "--env", env, "--to-nodes",
               "detector.evaluate_segmentation_model", "--params", params]
    started = time.perf_counter()
    done = subprocess.run(command, check=False, cwd=ROOT, env=ENV, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"recipe {name}: kedro run failed (rc {done.returncode}):\n{done.stderr[-3000:]}")
    metrics_file = data_root / "08_reporting" / "segmentation" / "detector_metrics.json"
    metrics = json.loads(metrics_file.read_text())
    row = _train_row(data_root / TIMINGS)
    return {
        "overrides": RECIPES[name],
        "command": " ".join(command[1:]),
        "train_iterations": metrics["train_iterations"],
        "final_loss": metrics["final_loss"],
        "train_wall_s": float(row["wall_s"]),
        "train_cpu_s": float(row["cpu_s"]),
        "run_wall_s": round(time.perf_counter() - started, 1),
        "ap50": _ap50(metrics),
    }



def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="quality")
    parser.add_argument("--recipes", default="committed,cosine_6e-4_600")
    parser.add_argument("--out", type=Path, default=RESULT)
    args = parser.parse_args()
    names = args.recipes.split(",")
    unknown = [n for n in names if n not in RECIPES]
    if unknown:
        raise SystemExit(f"--recipes: unknown {unknown}; known: {sorted(RECIPES)}")
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()
    data_root = _data_root(args.env)
    out = {"env": args.env, "commit": head, "cpus": os.cpu_count(), "recipes": {}}
    for name in names:
        out["recipes"][name] = run_recipe(name, args.env, data_root)
        base = out["recipes"].get(names[0])
        for result in out["recipes"].values():
            result["train_cpu_ratio_to_first"] = round(result["train_cpu_s"] / base["train_cpu_s"], 3)
        night = out["recipes"][name]["ap50"].get("night", {}).get("bbox", {})
        print(f"{name}: {out['recipes'][name]['train_iterations']} iterations, "
              f"{out['recipes'][name]['train_wall_s']:.0f} s wall, night traffic_sign AP50 "
              f"{night.get('traffic_sign')}", flush=True)
        # written after each recipe: a stopped benchmark keeps the recipes it finished
        args.out.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
