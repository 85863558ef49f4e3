"""Where a Mask R-CNN training iteration's time goes, and two levers on it, on a project's own frames.

The biggest node of both profiles is the detector's training (conf/base 200 iterations, conf/quality
1,000). This script builds the model, the training frames and the batches exactly as the pipeline
does (``segmentation.models.<name>``: crops, object bias, flips, seeds), then

- profiles the pipeline's loop (``torch.profiler``): each operator group's share of the CPU time,
  and how long preparing a batch (reading, decoding masks, cropping) takes beside the model's step;
- times the loop as the pipeline runs it against three others, each from the same initial weights on
  the same batches, in alternating order over the rounds: torchvision's own RoI poolers (the
  pipeline's spread RoI Align over torch's threads, ``segmentation.roi_pooling``; the weights after
  the timed iterations are compared), batches prepared by a worker process while the model trains
  (``DataLoader(num_workers=1)``; the batches are identical), and the model and its inputs in
  ``channels_last`` memory (the same arithmetic in another order).

Run it in a project folder whose annotation stage has run::

    python benchmarks/detector_training.py --project /path/to/run [--env base] [--iterations 10] \\
        [--rounds 2] [--out benchmarks/results/detector_training.json]

(``detector_training_quality.json``: the same with ``--env quality`` on conf/quality's frames.)
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import statistics
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "detector_training.json"
WARMUP = 2  # iterations before timing: the first allocate the model's buffers
# operator groups of the profile (the operators' own time, summed over threads), matched on the
# operator's name in this order
GROUPS = {
    "convolution backward": ("convolution_backward",),
    "convolution forward": ("convolution", "conv2d", "conv_transpose"),
    # torchvision's kernel runs on one thread; the pipeline's autograd node waits for its slices
    "roi_align backward": (
        "roi_align_backward", "GeneratedBackwardFor_torchvision_roi_align", "RoIAlignByChannelsBackward"
    ),
    "roi_align forward": ("roi_align",),
    "nms (one thread)": ("nms",),
    "group norm": ("group_norm",),
    "linear layers": ("addmm", "aten::mm", "linear"),
}


def _group(name: str) -> str:
    for group, keys in GROUPS.items():
        if any(k in name for k in keys):
            return group
    return "other operators"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--project", type=Path, required=True)
    parser.add_argument("--env", default="base")
    parser.add_argument("--model", default="detector", help="the model's namespace")
    parser.add_argument("--iterations", type=int, default=10, help="timed iterations per setting")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--out", type=Path, default=RESULT)
    args = parser.parse_args()
    out = args.out.resolve()

    import torch
    from kedro.framework.session import KedroSession
    from kedro.framework.startup import bootstrap_project
    from torch.profiler import ProfilerActivity, profile
    from torch.utils.data import DataLoader
    from torchvision.ops import MultiScaleRoIAlign

    from night_pipeline.segmentation import steps
    from night_pipeline.segmentation.data import collate
    from night_pipeline.segmentation.train import make_optimizer
    from night_pipeline.training import epoch_batches

    project = args.project.resolve()
    bootstrap_project(project)
    os.chdir(project)  # catalog paths are relative to the project root
    with KedroSession.create(project_path=project, env=args.env) as session:
        catalog = session.load_context().catalog
        shared = catalog.load("params:segmentation")
        params = catalog.load(f"params:segmentation.models.{args.model}")
        frame_index, annotations, data_split = (
            catalog.load(name) for name in ("frame_index", "annotations", "data_split")
        )

    # the model, frames and configuration train_segmentation_model trains
    initial, dataset, config = steps.detector_training_setup(
        steps.LabelledFrames(frame_index, annotations, data_split), shared, params
    )
    batches = epoch_batches(len(dataset), WARMUP + args.iterations, config.batch_size, config.seed, 0)

    def fresh(channels_last: bool = False, torchvision_pools: bool = False):
        torch.manual_seed(config.seed)  # the RPN and box heads sample with the global RNG
        model = copy.deepcopy(initial).train()
        model.transform._skip_resize = True
        if torchvision_pools:
            for name in ("box_roi_pool", "mask_roi_pool"):
                pool = getattr(model.roi_heads, name)
                setattr(model.roi_heads, name,
                        MultiScaleRoIAlign(pool.featmap_names, pool.output_size, pool.sampling_ratio))
        if channels_last:
            model = model.to(memory_format=torch.channels_last)
        return model, make_optimizer(model, config)

    def step(model, optimizer, images, targets, channels_last: bool = False) -> None:
        if channels_last:
            images = [im[None].contiguous(memory_format=torch.channels_last)[0] for im in images]
        loss = sum(model(images, targets).values())
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), config.grad_clip)
        optimizer.step()

    finals: list[tuple[str, dict]] = []  # (pooler, weights after the timed iterations) of every run

    def in_the_loop(channels_last: bool = False, torchvision_pools: bool = False):
        model, optimizer = fresh(channels_last, torchvision_pools)
        data_s = []
        for i, batch in enumerate(batches):
            if i == WARMUP:
                t0 = time.perf_counter()
            d0 = time.perf_counter()
            images, targets = collate([dataset[j] for j in batch])
            if i >= WARMUP:
                data_s.append(time.perf_counter() - d0)
            step(model, optimizer, images, targets, channels_last)
        if not channels_last:
            finals.append(("torchvision" if torchvision_pools else "pipeline", model.state_dict()))
        return (time.perf_counter() - t0) / args.iterations, statistics.median(data_s)

    def worker_process():
        model, optimizer = fresh()
        loader = DataLoader(dataset, batch_sampler=batches, collate_fn=collate, num_workers=1,
                            generator=torch.Generator())
        for i, (images, targets) in enumerate(loader):
            if i == WARMUP:
                t0 = time.perf_counter()
            step(model, optimizer, images, targets)
        return (time.perf_counter() - t0) / args.iterations, None

    settings = {
        "the pipeline's loop": in_the_loop,
        "torchvision's RoI poolers": lambda: in_the_loop(torchvision_pools=True),
        "batches from a worker process": worker_process,
        "channels_last": lambda: in_the_loop(channels_last=True),
    }
    seconds: dict[str, list[float]] = {name: [] for name in settings}
    data_s: list[float] = []
    for r in range(args.rounds):
        for name in settings if r % 2 == 0 else reversed(list(settings)):
            per_iteration, data = settings[name]()
            seconds[name].append(per_iteration)
            if data is not None and name == "the pipeline's loop":
                data_s.append(data)
            print(f"{name}: {per_iteration:.3f} s an iteration", flush=True)

    first = finals[0][1]
    equal_to_first = [
        {"poolers": name, "equal": all(torch.equal(state[k], v) for k, v in first.items())}
        for name, state in finals
    ]

    # the profile of the model step (data preparation excluded, timed above), with either pooler
    prepared = [collate([dataset[j] for j in batch]) for batch in batches]

    def profiled(torchvision_pools: bool) -> dict[str, float]:
        model, optimizer = fresh(torchvision_pools=torchvision_pools)
        for images, targets in prepared[:WARMUP]:
            step(model, optimizer, images, targets)
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            for images, targets in prepared[WARMUP:]:
                step(model, optimizer, images, targets)
        shares: dict[str, float] = {}
        for event in prof.key_averages():
            shares[_group(event.key)] = shares.get(_group(event.key), 0.0) + event.self_cpu_time_total
        total = sum(shares.values())
        return {k: round(v / total, 3) for k, v in sorted(shares.items(), key=lambda kv: -kv[1])}

    base = statistics.median(seconds["the pipeline's loop"])
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True, check=False).stdout.strip()
    report = {
        "config": {
            "project_env": args.env, "model": args.model, "iterations": args.iterations,
            "rounds": args.rounds, "batch": f"{config.batch_size} crops of {list(dataset.crop or ())}",
            "threads": torch.get_num_threads(), "torch": torch.__version__,
            "machine": platform.machine(), "cpus": os.cpu_count(), "commit": commit,
            "note": "medians over the rounds; speedups against the pipeline's loop in the same run "
                    "(> 1: faster)",
        },
        "seconds_per_iteration": {k: [round(v, 3) for v in vs] for k, vs in seconds.items()},
        "speedup": {k: round(base / statistics.median(vs), 3) for k, vs in seconds.items()},
        "batch_preparation_s": round(statistics.median(data_s), 3),
        "batch_preparation_share": round(statistics.median(data_s) / base, 3),
        # every run of either pooler against the first run, in the order they ran
        "weights_equal_to_the_first_run": equal_to_first,
        "model_step_time_share": {
            "the pipeline's loop": profiled(torchvision_pools=False),
            "torchvision's RoI poolers": profiled(torchvision_pools=True),
        },
    }
    out.write_text(json.dumps(report, indent=1) + "\n")
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
