"""Mask R-CNN speed at the demo configuration against torchvision's default configuration.

Training: seconds per iteration on the demo's training input (a batch of 4 full-detail 256x256 crops
of synthetic-drive frames). Inference: frames per second on whole 640x512 frames. Baseline:
``torchvision.models.detection.maskrcnn_resnet50_fpn`` (ResNet-50, frozen BatchNorm, default anchors
and heads) with the same classes and the same internal size (min_size 512, max_size 640), in the same
run and with the same thread count. Usage::

    nice -n 10 python benchmarks/segmentation_speed.py [--threads 2] [--iterations 3]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
import torch
import yaml
from torchvision.models.detection import maskrcnn_resnet50_fpn

from night_pipeline.annotation.masks import encode_rle
from night_pipeline.segmentation.data import FrameDataset, Sampling, collate
from night_pipeline.segmentation.model import build_maskrcnn
from night_pipeline.segmentation.records import FrameRecord

ROOT = Path(__file__).resolve().parents[1]


def _frames(n: int = 8) -> list[FrameRecord]:
    """Real frames of the synthetic drive when generated, else random frames with boxes."""
    raw = ROOT / "data" / "01_raw" / "synthetic_drive"
    records = []
    coco_path = raw / "night_1" / "instances_coco.json"
    if coco_path.exists():
        coco = json.loads(coco_path.read_text())
        by_image: dict[int, list] = {}
        for a in coco["annotations"]:
            by_image.setdefault(a["image_id"], []).append(a)
        for im in coco["images"][50 : 50 + n]:
            anns = by_image.get(im["id"], [])
            records.append(
                FrameRecord(
                    im["frame_id"],
                    str(raw / im["file_name"]),
                    "night",
                    [a["category_id"] for a in anns],
                    [a["segmentation"] for a in anns],
                )
            )
        return records
    import cv2

    tmp = ROOT / "data" / "08_reporting" / "bench_frames"
    tmp.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    for i in range(n):
        image = (rng.random((512, 640)) * 255).astype(np.uint8)
        mask = np.zeros((512, 640), np.uint8)
        mask[200:230, 300:330] = 1
        cv2.imwrite(str(tmp / f"{i}.png"), image)
        records.append(FrameRecord(str(i), str(tmp / f"{i}.png"), "night", [1], [encode_rle(mask)]))
    return records


def _time_training(model, dataset, iterations: int, batch: int) -> tuple[float, float]:
    """Median wall seconds and median process CPU seconds of one training iteration."""
    model.train()
    model.transform._skip_resize = True
    opt = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=1e-4)
    times, cpu = [], []
    for it in range(iterations + 1):
        images, targets = collate([dataset[(it * batch + j) % len(dataset)] for j in range(batch)])
        t0, c0 = time.perf_counter(), time.process_time()
        loss = sum(model(images, targets).values())
        opt.zero_grad()
        loss.backward()
        opt.step()
        if it:  # the first iteration warms up
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    return float(np.median(times)), float(np.median(cpu))


@torch.no_grad()
def _time_inference(model, records, frames: int) -> tuple[float, float]:
    """Frames per wall second and per process CPU second."""
    model.eval()
    images = [FrameDataset(records)[i][0] for i in range(frames)]
    model([images[0]])
    t0, c0 = time.perf_counter(), time.process_time()
    for image in images:
        model([image])
    return frames / (time.perf_counter() - t0), frames / (time.process_time() - c0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--frames", type=int, default=4)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "segmentation_speed.json"))
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    params = yaml.safe_load((ROOT / "conf" / "base" / "parameters_segmentation.yml").read_text())
    demo = params["segmentation"]["models"]["detector"]
    classes, train = demo["classes"], demo["train"]
    records = _frames()
    crops = FrameDataset(records, Sampling(crop=train["crop"], object_bias=train["object_bias"]), seed=0)
    torch.manual_seed(0)
    models = {
        "demo (resnet18 GroupNorm FPN-128, anchors 16-256)": build_maskrcnn(classes, **demo["model"]),
        "torchvision default (maskrcnn_resnet50_fpn)": maskrcnn_resnet50_fpn(
            weights=None,
            weights_backbone=None,
            num_classes=len(classes) + 1,
            min_size=demo["model"]["min_size"],
            max_size=demo["model"]["max_size"],
        ),
    }
    rows = {}
    for name, model in models.items():
        train_wall, train_cpu = _time_training(model, crops, args.iterations, train["batch_size"])
        fps_wall, fps_cpu = _time_inference(model, records, args.frames)
        rows[name] = {
            "train_s_per_iteration": train_wall,
            "train_cpu_s_per_iteration": train_cpu,
            "inference_fps": fps_wall,
            "inference_frames_per_cpu_s": fps_cpu,
            "parameters_m": sum(p.numel() for p in model.parameters()) / 1e6,
        }
    demo_row, base_row = rows.values()
    result = {
        "config": {
            "threads": args.threads,
            "iterations": args.iterations,
            "frames": args.frames,
            "train_batch": f"{train['batch_size']} crops of {train['crop']}",
            "inference_input": "whole 640x512 frames",
            "torch": torch.__version__,
            "machine": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
            "note": "shared 2-core machine: compare the ratios; CPU seconds are less sensitive to "
            "other load than wall seconds (2 threads: 2 CPU s ~ 1 s on two free cores)",
        },
        "results": rows,
        "ratio": {
            "train_speedup": base_row["train_s_per_iteration"] / demo_row["train_s_per_iteration"],
            "inference_speedup": demo_row["inference_fps"] / base_row["inference_fps"],
            "train_speedup_cpu": base_row["train_cpu_s_per_iteration"]
            / demo_row["train_cpu_s_per_iteration"],
            "inference_speedup_cpu": demo_row["inference_frames_per_cpu_s"]
            / base_row["inference_frames_per_cpu_s"],
        },
    }
    header = ("model", "train s/it", "cpu s/it", "infer fps", "fr/cpu-s", "params M")
    print(f"{header[0]:52s} " + " ".join(f"{h:>9s}" for h in header[1:]))
    for name, r in rows.items():
        print(
            f"{name:52s} {r['train_s_per_iteration']:9.2f} {r['train_cpu_s_per_iteration']:9.2f} "
            f"{r['inference_fps']:9.3f} {r['inference_frames_per_cpu_s']:9.3f} {r['parameters_m']:9.1f}"
        )
    ratio = result["ratio"]
    print(
        f"demo vs default: training {ratio['train_speedup']:.2f}x (wall) / {ratio['train_speedup_cpu']:.2f}x "
        f"(cpu) faster, inference {ratio['inference_speedup']:.2f}x / {ratio['inference_speedup_cpu']:.2f}x"
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
