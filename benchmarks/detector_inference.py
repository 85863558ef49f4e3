"""Mask R-CNN test-time settings on a trained detector: the ``inference`` block of
``segmentation.models.<name>`` (RPN proposals before and after NMS, detections per image) and the
batch size, each against the model's own settings in the same run.

For every setting: the evaluation step as the pipeline runs it (its test frames, its AP; the night
traffic-sign AP50 is the figure conf/quality's target keeps within 0.01), and the ``instances``
step timed over a fixed subset of frames, with how many of its instances differ from the
baseline's. Settings run in alternating order over the rounds. Run it in a project folder whose
detector has trained (e.g. after a conf/quality run's segmentation stage)::

    python benchmarks/detector_inference.py --project /path/to/run --env quality [--rounds 2] \\
        [--frames 120] [--out benchmarks/results/detector_inference.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "detector_inference.json"
# name -> (the model block's ``inference`` settings, eval_batch_size or None for the profile's own)
SETTINGS = {
    "model's own": ({}, None),
    "post-NMS proposals 300": ({"rpn_post_nms_top_n": 300}, None),
    "post-NMS proposals 200": ({"rpn_post_nms_top_n": 200}, None),
    "post-NMS proposals 150": ({"rpn_post_nms_top_n": 150}, None),
    "post-NMS proposals 100": ({"rpn_post_nms_top_n": 100}, None),
    "pre 500 / post 200": ({"rpn_pre_nms_top_n": 500, "rpn_post_nms_top_n": 200}, None),
    "detections 50": ({"detections_per_img": 50}, None),
    "batch 1": ({}, 1),
    "batch 4": ({}, 4),
}

MODEL_TEST_TIME = ("rpn_pre_nms_top_n_test", "rpn_post_nms_top_n_test", "box_detections_per_img")


def _night_sign_ap50(metrics: dict) -> float:
    return float(metrics["per_condition"]["night"]["bbox"]["per_class"]["traffic_sign"]["map_50"])


def _timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - wall, time.process_time() - cpu


def _rows(instances) -> set:
    cols = ["frame_id", "class", "x0", "y0", "x1", "y1"]
    return set(instances[cols].round(1).itertuples(index=False, name=None))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--project", type=Path, required=True)
    parser.add_argument("--env", default="quality")
    parser.add_argument("--model", default="detector", help="the model's namespace")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--frames", type=int, default=120, help="frames the instances step is timed on")
    parser.add_argument("--settings", nargs="*", default=list(SETTINGS), help="names from SETTINGS")
    parser.add_argument("--out", type=Path, default=RESULT)
    args = parser.parse_args()
    out = args.out.resolve()

    import torch
    from kedro.framework.session import KedroSession
    from kedro.framework.startup import bootstrap_project

    from night_pipeline.segmentation import steps

    project = args.project.resolve()
    bootstrap_project(project)
    os.chdir(project)  # catalog paths are relative to the project root
    with KedroSession.create(project_path=project, env=args.env) as session:
        catalog = session.load_context().catalog
        model = catalog.load(f"{args.model}.segmentation_model")
        # the instances step as a run with predicted instances makes them, whatever the profile reads
        shared = {**catalog.load("params:segmentation"), "progress": False, "source": "predicted"}
        params = catalog.load(f"params:segmentation.models.{args.model}")
        frames = steps.LabelledFrames(
            *(catalog.load(name) for name in ("frame_index", "annotations", "data_split"))
        )
    index = frames.frame_index.sort_values("frame_id")
    subset = index.iloc[:: max(1, len(index) // args.frames)].head(args.frames)

    runs: dict[str, list[dict]] = {name: [] for name in args.settings}
    baseline_rows = None
    for r in range(args.rounds):
        for name in args.settings if r % 2 == 0 else reversed(args.settings):
            inference, batch = SETTINGS[name]
            run_params = {**params, "inference": inference}
            if batch is not None:
                run_params["eval_batch_size"] = batch
            metrics, eval_s, eval_cpu = _timed(
                lambda p=run_params: steps.evaluate_segmentation_model(model, frames, shared, p)
            )
            instances, pred_s, pred_cpu = _timed(
                lambda p=run_params: steps.predict_instances(model, subset, shared, p)
            )
            rows = _rows(instances)
            if name == "model's own":
                baseline_rows = rows
            runs[name].append({
                "evaluation_s": eval_s, "evaluation_cpu_s": eval_cpu,
                "instances_s": pred_s, "instances_cpu_s": pred_cpu,
                "night_traffic_sign_ap50": _night_sign_ap50(metrics),
                "overall_bbox_map_50": float(metrics["overall"]["bbox"]["map_50"]),
                "instances": len(rows), "rows": rows,
            })
            print(name, {k: v for k, v in runs[name][-1].items() if k != "rows"}, flush=True)

    base = runs["model's own"]
    base_eval = statistics.median(x["evaluation_s"] for x in base)
    base_pred = statistics.median(x["instances_s"] for x in base)
    results = {}
    for name, xs in runs.items():
        differ = len(xs[-1]["rows"] ^ baseline_rows) if baseline_rows is not None else None
        results[name] = {
            "inference": SETTINGS[name][0],
            "eval_batch_size": SETTINGS[name][1] or params.get("eval_batch_size", 2),
            "evaluation_s": [round(x["evaluation_s"], 1) for x in xs],
            "evaluation_cpu_s": [round(x["evaluation_cpu_s"], 1) for x in xs],
            "instances_s": [round(x["instances_s"], 1) for x in xs],
            "instances_cpu_s": [round(x["instances_cpu_s"], 1) for x in xs],
            "evaluation_speedup": round(base_eval / statistics.median(x["evaluation_s"] for x in xs), 3),
            "instances_speedup": round(base_pred / statistics.median(x["instances_s"] for x in xs), 3),
            "night_traffic_sign_ap50": xs[-1]["night_traffic_sign_ap50"],
            "overall_bbox_map_50": xs[-1]["overall_bbox_map_50"],
            "instances": xs[-1]["instances"],
            "instances_differing_from_baseline": differ,
        }
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True, check=False).stdout.strip()
    report = {
        "config": {
            "project_env": args.env, "model": args.model, "rounds": args.rounds,
            "instances_frames": len(subset), "evaluation_frames": "the evaluation step's (eval_every)",
            "model_settings": {k: params["model"].get(k) for k in MODEL_TEST_TIME},
            "threads": torch.get_num_threads(), "torch": torch.__version__, "machine": platform.machine(),
            "cpus": os.cpu_count(), "commit": commit,
            "note": "medians over the rounds; speedups against the model's own settings in the same run",
        },
        "results": results,
    }
    out.write_text(json.dumps(report, indent=1) + "\n")
    print(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
