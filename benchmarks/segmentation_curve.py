"""AP50 of the demo Mask R-CNN recipe against training minutes on the synthetic drive, day and night.

Trains the conf/base recipe (resnet18 GroupNorm FPN-128, AdamW 3e-4 with 100 warm-up steps, anchors
16-256 px, batches of 4 full-detail 256x256 crops centred on objects) on the train split (split by
place, 50 m places, seed 0: the annotation pipeline's default) of the generated synthetic drive, and
evaluates on the whole test split (day and night frames) at the listed iteration counts.

Training minutes are *2-core equivalent*: the process's CPU seconds spent training (evaluation
excluded) / 2 threads / 60, because the shared machine gave the run a varying fraction of its two
cores; the wall minutes on the shared machine are recorded next to them.

    OMP_WAIT_POLICY=PASSIVE nice -n 10 python benchmarks/segmentation_curve.py run 36 \
        benchmarks/results/segmentation_curve.json 100,200,300,450,600,800,1000,1200,1500 \
        --wall-cap 45 --day-stride 4
    python benchmarks/segmentation_curve.py report benchmarks/results/segmentation_curve.json
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import pandas as pd
import torch

from night_pipeline.annotation.split import split_by_place
from night_pipeline.segmentation.data import FrameDataset, Sampling
from night_pipeline.segmentation.evaluate import evaluate_predictions
from night_pipeline.segmentation.inference import predict
from night_pipeline.segmentation.model import build_maskrcnn
from night_pipeline.segmentation.records import FrameRecord
from night_pipeline.segmentation.train import TrainConfig, train_detector
from night_pipeline.training import RunOptions

RAW = Path("data/01_raw/synthetic_drive")
CLASSES = ["traffic_sign", "street_lamp", "car", "person", "bicycle"]


def load(place_length_m: float = 50.0, seed: int = 0):
    trav = pd.read_csv(RAW / "traversals.csv")
    frames, recs = [], {}
    for t, c in zip(trav.traversal, trav.condition, strict=True):
        m = pd.read_csv(RAW / t / "metadata.csv")
        m["traversal"], m["condition"], m["seq"] = t, c, range(len(m))
        frames.append(m)
        coco = json.loads((RAW / t / "instances_coco.json").read_text())
        cats = {x["id"]: x["name"] for x in coco["categories"]}
        by_img: dict[int, list] = {}
        for a in coco["annotations"]:
            by_img.setdefault(a["image_id"], []).append(a)
        for im in coco["images"]:
            anns = by_img.get(im["id"], [])
            recs[im["frame_id"]] = FrameRecord(
                im["frame_id"],
                str(RAW / im["file_name"]),
                c,
                [CLASSES.index(cats[a["category_id"]]) + 1 for a in anns],
                [a["segmentation"] for a in anns],
            )
    frames = pd.concat(frames, ignore_index=True)
    split, summary = split_by_place(
        frames, {"train": 0.7, "val": 0.15, "test": 0.15}, seed, place_length_m=place_length_m
    )
    return frames, split, summary, recs


class _Stop(Exception):
    pass


def run(budget_min: float, out: str, eval_at: list[int], wall_cap_min: float, day_stride: int = 1) -> None:
    torch.set_num_threads(2)
    _, split, summary, recs = load()
    train = [recs[f] for f in split.frame_id[split.split == "train"]]
    test = [recs[f] for f in split.frame_id[split.split == "test"]]
    day = [r for r in test if r.condition == "day"]
    test = [r for r in test if r.condition != "day"] + day[::day_stride]
    model_kw = dict(
        class_names=CLASSES,
        backbone="resnet18",
        norm="group",
        fpn_channels=128,
        mask_head_channels=128,
        representation_size=512,
        anchor_sizes=[16, 32, 64, 128, 256],
        min_size=512,
        max_size=640,
        rpn_post_nms_top_n_train=500,
        box_batch_size_per_image=128,
        rpn_pre_nms_top_n_test=1000,
        rpn_post_nms_top_n_test=500,
    )
    cfg = TrainConfig(
        epochs=100,
        steps_per_epoch=50,
        batch_size=4,
        optimizer="adamw",
        lr=3e-4,
        warmup_steps=100,
        hflip=0.5,
        seed=0,
    )
    model = build_maskrcnn(**model_kw)
    ds = FrameDataset(train, Sampling(hflip=0.5, crop=[256, 256]), seed=0)
    state = {"rows": [], "eval_cpu": 0.0, "cpu0": time.process_time(), "wall0": time.perf_counter()}

    def on_epoch_end(epoch, m, history):
        train_s = sum(h["seconds"] for h in history)
        equiv_min = (time.process_time() - state["cpu0"] - state["eval_cpu"]) / 2 / 60
        over = equiv_min > budget_min or (time.perf_counter() - state["wall0"]) / 60 > wall_cap_min
        it = (epoch + 1) * cfg.steps_per_epoch
        if it in eval_at or over:
            t0, c0 = time.perf_counter(), time.process_time()
            preds = [p for _, p in predict(m, test, batch_size=2, progress=False)]
            res = evaluate_predictions(test, preds, CLASSES)
            state["eval_cpu"] += time.process_time() - c0
            row = {
                "iterations": it,
                "train_minutes_2core": round(equiv_min, 2),
                "train_wall_minutes_shared": round(train_s / 60, 2),
                "loss": round(history[-1]["loss"], 4),
                "eval_seconds": round(time.perf_counter() - t0, 1),
            }
            for cond, r in res["per_condition"].items():
                for iou in ("bbox", "segm"):
                    row[f"{cond}_{iou}_AP50"] = r[iou]["map_50"]
                    row[f"{cond}_{iou}_AP50_traffic_sign"] = r[iou]["per_class"]["traffic_sign"]["map_50"]
                    row[f"{cond}_{iou}_mAP"] = r[iou]["map"]
                row[f"{cond}_AP50_per_class_bbox"] = {
                    k: v["map_50"] for k, v in r["bbox"]["per_class"].items()
                }
            state["rows"].append(row)
            print(json.dumps(row), flush=True)
            Path(out).write_text(
                json.dumps(
                    {
                        "model": model_kw,
                        "train": cfg.__dict__,
                        "crop": [256, 256],
                        "split": summary,
                        "train_frames": len(train),
                        "test_frames": len(test),
                        "rows": state["rows"],
                    },
                    indent=1,
                    default=str,
                )
            )
            m.train()
        if over:
            raise _Stop

    try:
        train_detector(model, ds, cfg, RunOptions(progress=False), on_epoch_end=on_epoch_end)
    except _Stop:
        pass


def report(path: str, out_dir: str = "docs/results") -> None:
    """Write ``<stem>.csv``, ``<stem>.table.md`` and ``<stem>.png`` of the curve JSON into ``out_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = json.loads(Path(path).read_text())
    rows = data["rows"]
    base = Path(out_dir) / Path(path).stem
    cols = [
        "iterations",
        "train_minutes_2core",
        "train_wall_minutes_shared",
        "loss",
        "night_bbox_AP50_traffic_sign",
        "night_segm_AP50_traffic_sign",
        "day_bbox_AP50_traffic_sign",
        "day_segm_AP50_traffic_sign",
        "night_bbox_AP50",
        "day_bbox_AP50",
        "night_segm_AP50",
        "day_segm_AP50",
    ]
    with open(f"{base}.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    fig, ax = plt.subplots(figsize=(6.4, 4))
    x = [r["train_minutes_2core"] for r in rows]
    for key, label, style in (
        ("night_bbox_AP50_traffic_sign", "traffic_sign, night (bbox)", "o-"),
        ("day_bbox_AP50_traffic_sign", "traffic_sign, day (bbox)", "s--"),
        ("night_segm_AP50_traffic_sign", "traffic_sign, night (segm)", "^:"),
        ("night_bbox_AP50", "all classes, night (bbox)", "x-"),
    ):
        ax.plot(x, [r.get(key) if r.get(key) is not None else float("nan") for r in rows], style, label=label)
    ax.axhline(0.5, color="grey", lw=0.8, ls="--", label="conf/quality target (traffic_sign, night)")
    ax.set_xlim(left=0)
    ax.set_xlabel("training minutes (2-core equivalent, CPU)")
    ax.set_ylabel("AP50 on the test split")
    ax.set_ylim(0, 1)
    ax.legend(fontsize=8)
    ax.set_title("Mask R-CNN from scratch on the synthetic drive")
    fig.tight_layout()
    fig.savefig(f"{base}.png", dpi=110)
    lines = [
        "| iterations | train min (2-core) | wall min (shared) | traffic_sign AP50 night bbox / segm | "
        "traffic_sign AP50 day bbox / segm | all-class AP50 night / day (bbox) |",
        "|---:|---:|---:|---|---|---|",
    ]

    def f3(v):
        return "-" if v is None else f"{v:.3f}"

    for r in rows:
        lines.append(
            f"| {r['iterations']} | {r['train_minutes_2core']:.1f} | {r['train_wall_minutes_shared']:.1f} | "
            f"{f3(r.get('night_bbox_AP50_traffic_sign'))} / {f3(r.get('night_segm_AP50_traffic_sign'))} | "
            f"{f3(r.get('day_bbox_AP50_traffic_sign'))} / {f3(r.get('day_segm_AP50_traffic_sign'))} | "
            f"{f3(r.get('night_bbox_AP50'))} / {f3(r.get('day_bbox_AP50'))} |"
        )
    Path(f"{base}.table.md").write_text("\n".join(lines) + "\n")
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("budget_min", type=float)
    r.add_argument("out")
    r.add_argument("eval_at")
    r.add_argument("--wall-cap", type=float, default=120.0)
    r.add_argument("--day-stride", type=int, default=1, help="evaluate every n-th day test frame")
    p = sub.add_parser("report")
    p.add_argument("path")
    p.add_argument("--out-dir", default="docs/results")
    args = parser.parse_args()
    if args.cmd == "run":
        run(
            args.budget_min,
            args.out,
            [int(v) for v in args.eval_at.split(",")],
            args.wall_cap,
            args.day_stride,
        )
    else:
        report(args.path, args.out_dir)


if __name__ == "__main__":
    main()
