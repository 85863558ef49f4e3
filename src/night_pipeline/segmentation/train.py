"""Training loop for torchvision detection models: warm-up, progress bar, atomic checkpoints, resume."""

from __future__ import annotations

import hashlib
import json
import logging
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import torch
from torch import nn
from tqdm.auto import tqdm

from night_pipeline.segmentation.data import FrameDataset, collate
from night_pipeline.training import (
    RunOptions,
    epoch_batches,
    load_checkpoint,
    resolve_device,
    rng_state,
    save_atomic,
    set_rng_state,
)

log = logging.getLogger(__name__)

OPTIMISERS = ("sgd", "adamw")
SCHEDULES = ("constant", "cosine", "step")
CHECKPOINT_NAME = "last.pt"


@dataclass
class TrainConfig:
    """Everything that decides the training run (its fingerprint decides whether a checkpoint resumes)."""

    epochs: int = 1
    steps_per_epoch: int | None = None  # None: one pass over the frames per epoch
    batch_size: int = 2
    optimizer: str = "adamw"
    lr: float = 3e-4
    momentum: float = 0.9
    weight_decay: float = 1e-4
    warmup_steps: int = 50
    schedule: str = "constant"
    step_milestones: tuple[float, ...] = (0.75,)  # fractions of all steps, for schedule "step"
    grad_clip: float | None = 10.0
    hflip: float = 0.5
    seed: int = 0

    def validate(self) -> None:
        if self.optimizer not in OPTIMISERS:
            raise ValueError(
                f"segmentation training: optimizer must be one of {OPTIMISERS}, got {self.optimizer!r}"
            )
        if self.schedule not in SCHEDULES:
            raise ValueError(
                f"segmentation training: schedule must be one of {SCHEDULES}, got {self.schedule!r}"
            )
        if self.epochs < 1 or self.batch_size < 1:
            raise ValueError("segmentation training: epochs and batch_size must be >= 1")


def fingerprint(config: TrainConfig, model_config: dict, data_ids: list[str]) -> str:
    """Hash of the training config, the model config and the training frames."""
    blob = json.dumps(
        {"train": asdict(config), "model": model_config, "data": data_ids}, sort_keys=True, default=str
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def make_optimizer(model: nn.Module, config: TrainConfig) -> torch.optim.Optimizer:
    params = [p for p in model.parameters() if p.requires_grad]
    if config.optimizer == "sgd":
        return torch.optim.SGD(
            params, lr=config.lr, momentum=config.momentum, weight_decay=config.weight_decay
        )
    return torch.optim.AdamW(params, lr=config.lr, weight_decay=config.weight_decay)


def make_scheduler(optimizer: torch.optim.Optimizer, config: TrainConfig, total_steps: int):
    warmup = max(int(config.warmup_steps), 0)

    def factor(step: int) -> float:
        if warmup and step < warmup:
            return 0.001 + (1 - 0.001) * step / warmup
        if config.schedule == "cosine":
            progress = (step - warmup) / max(total_steps - warmup, 1)
            return 0.5 * (1 + math.cos(math.pi * min(progress, 1.0)))
        if config.schedule == "step":
            return 0.1 ** sum(step >= m * total_steps for m in config.step_milestones)
        return 1.0

    return torch.optim.lr_scheduler.LambdaLR(optimizer, factor)


def train_detector(
    model: nn.Module,
    dataset: FrameDataset,
    config: TrainConfig,
    run: RunOptions = RunOptions(),  # noqa: B008  (frozen: a shared default is safe)
    on_epoch_end: Callable[[int, nn.Module, list[dict]], None] | None = None,
) -> tuple[nn.Module, list[dict]]:
    """Train ``model`` on ``dataset``; returns the model (eval mode, on CPU) and per-epoch history.

    A checkpoint (model, optimiser, scheduler, epoch, random state, history) is written atomically
    after every epoch to ``run.checkpoint_dir/last.pt``; with ``run.resume`` a matching checkpoint
    continues the run where it stopped. A non-finite loss raises ``FloatingPointError`` before
    anything is saved.
    """
    config.validate()
    if len(dataset) == 0:
        raise ValueError("segmentation training: no training frames")
    device = resolve_device(run.device)
    torch.manual_seed(config.seed)
    model.to(device)
    transform = getattr(model, "transform", None)
    if transform is not None:
        transform._skip_resize = dataset.crop is not None or abs(dataset.scale - 1.0) > 1e-6
    steps = int(config.steps_per_epoch or math.ceil(len(dataset) / config.batch_size))
    optimizer = make_optimizer(model, config)
    scheduler = make_scheduler(optimizer, config, steps * config.epochs)
    model_config = getattr(model, "night_pipeline_config", {})
    fp = fingerprint(config, model_config, [r.frame_id for r in dataset.records])
    ckpt_path = run.checkpoint_path(CHECKPOINT_NAME)
    start_epoch, history = 0, []
    state = (
        load_checkpoint(ckpt_path, fp, device, parameter="segmentation.checkpoint_dir")
        if run.resume
        else None
    )
    if state is not None:
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        set_rng_state(state["rng"])
        start_epoch, history = int(state["epoch"]) + 1, list(state["history"])
        log.info("resuming segmentation training from %s after epoch %d", ckpt_path, start_epoch)
    done_here = 0
    for epoch in range(start_epoch, config.epochs):
        if run.stop_after_epochs is not None and done_here >= run.stop_after_epochs:
            break
        model.train()
        dataset.epoch = epoch
        batches = epoch_batches(len(dataset), steps, config.batch_size, config.seed, epoch)
        running, sums, t0 = None, {}, time.perf_counter()
        desc = f"mask r-cnn epoch {epoch + 1}/{config.epochs}"
        bar = tqdm(batches, desc=desc, disable=not run.progress, leave=False)
        for step, batch in enumerate(bar):
            images, targets = collate([dataset[i] for i in batch])
            images = [im.to(device) for im in images]
            targets = [{k: v.to(device) for k, v in t.items()} for t in targets]
            losses = model(images, targets)
            loss = sum(losses.values())
            if not torch.isfinite(loss):
                parts = {k: round(v.item(), 4) for k, v in losses.items()}
                raise FloatingPointError(
                    f"segmentation training: loss is {loss.item()} at epoch {epoch + 1} step {step + 1} "
                    f"({parts}); lower lr (now {scheduler.get_last_lr()[0]:.2e}) or raise warmup_steps. "
                    "Nothing was saved for this epoch."
                )
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if config.grad_clip:
                torch.nn.utils.clip_grad_norm_(model.parameters(), config.grad_clip)
            optimizer.step()
            scheduler.step()
            value = loss.item()
            running = value if running is None else 0.9 * running + 0.1 * value
            for k, v in losses.items():
                sums[k] = sums.get(k, 0.0) + v.item()
            bar.set_postfix(loss=f"{running:.3f}", lr=f"{scheduler.get_last_lr()[0]:.1e}")
        bar.close()
        history.append(
            {
                "epoch": epoch + 1,
                "steps": steps,
                "loss": sum(sums.values()) / steps,
                **{k: v / steps for k, v in sums.items()},
            }
        )
        log.info(
            "segmentation epoch %d/%d: loss %.4f in %.0f s",
            epoch + 1,
            config.epochs,
            history[-1]["loss"],
            time.perf_counter() - t0,  # logged, not kept: the same configuration gives the same model file
        )
        if ckpt_path is not None:
            save_atomic(
                {
                    "fingerprint": fp,
                    "epoch": epoch,
                    "model": model.state_dict(),
                    "optimizer": optimizer.state_dict(),
                    "scheduler": scheduler.state_dict(),
                    "rng": rng_state(),
                    "history": history,
                    "model_config": model_config,
                },
                ckpt_path,
            )
        done_here += 1
        if on_epoch_end is not None:
            on_epoch_end(epoch, model, history)
    if transform is not None:
        transform._skip_resize = False
    model.eval()
    model.to("cpu")
    return model, history
