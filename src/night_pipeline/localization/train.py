"""Training and inference of the pose regressor: Adam, progress bar, atomic checkpoints, resume.

A checkpoint (model, loss weights ``s_x``/``s_q``, optimiser, epoch, random state, history) is
written after every epoch to ``<checkpoint_dir>/last.pt`` (temporary name, then rename); with
``resume`` a checkpoint of the same configuration (fingerprint of the training config, the model
config, the masking and the training frames) continues the run after its last epoch.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from night_pipeline.localization.data import PoseFrameDataset, collate
from night_pipeline.localization.loss import HomoscedasticPoseLoss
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
CHECKPOINT_NAME = "last.pt"


@dataclass
class TrainConfig:
    """Everything that decides a training run."""

    epochs: int = 1
    batch_size: int = 16
    steps_per_epoch: int | None = None  # None: one pass over the frames (rounded up) per epoch
    lr: float = 1e-4
    betas: tuple[float, float] = (0.9, 0.999)
    s_x: float = 0.6
    s_q: float = 0.2
    seed: int = 0
    bn_recalibration_batches: int | None = None  # see recalibrate_batchnorm; None/0: off

    def validate(self) -> None:
        if self.epochs < 1 or self.batch_size < 2:
            raise ValueError(
                "localization training: epochs must be >= 1 and batch_size >= 2 "
                "(BatchNorm needs two frames per batch)"
            )
        if self.lr <= 0:
            raise ValueError("localization training: lr must be > 0")


def fingerprint(config: TrainConfig, model_config: dict, masked: bool, data: dict) -> str:
    blob = json.dumps(
        {"train": asdict(config), "model": model_config, "masked": masked, "data": data},
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def train_regressor(
    model: nn.Module,
    dataset: PoseFrameDataset,
    config: TrainConfig,
    run: RunOptions = RunOptions(),  # noqa: B008  (frozen: a shared default is safe)
    name: str = "pose regressor",
) -> tuple[nn.Module, HomoscedasticPoseLoss, list[dict]]:
    """Train ``model`` on ``dataset`` with the learned homoscedastic loss and Adam.

    Returns the model (eval mode, on CPU), the loss module (its learned ``s_x``, ``s_q``) and the
    per-epoch history. A non-finite loss raises ``FloatingPointError`` before the epoch is saved.
    """
    config.validate()
    if len(dataset) < 2:
        raise ValueError(f"localization training: {len(dataset)} training frame(s); at least 2 are needed")
    dev = resolve_device(run.device)
    torch.manual_seed(config.seed)
    loss_fn = HomoscedasticPoseLoss(config.s_x, config.s_q)
    model.to(dev)
    loss_fn.to(dev)
    optimiser = torch.optim.Adam(
        [*model.parameters(), *loss_fn.parameters()], lr=config.lr, betas=tuple(config.betas)
    )
    steps = int(config.steps_per_epoch or math.ceil(len(dataset) / config.batch_size))
    model_config = getattr(model, "night_pipeline_config", {})
    fp = fingerprint(
        config,
        model_config,
        dataset.masked,
        {
            "frames": dataset.frame_ids,
            "resize": dataset.resize_height,
            "crop": dataset.crop,
            "mean": dataset.mean.tolist(),
            "std": dataset.std.tolist(),
        },
    )
    ckpt = run.checkpoint_path(CHECKPOINT_NAME)
    start, history = 0, []
    state = (
        load_checkpoint(ckpt, fp, dev, parameter="localization.regressor.checkpoint_dir")
        if run.resume
        else None
    )
    if state is not None:
        model.load_state_dict(state["model"])
        loss_fn.load_state_dict(state["loss"])
        # "optimizer", as the other loops name it; checkpoints written before said "optimiser"
        optimiser.load_state_dict(state["optimizer"] if "optimizer" in state else state["optimiser"])
        set_rng_state(state["rng"])
        start, history = int(state["epoch"]) + 1, list(state["history"])
        log.info("%s: resuming from %s after epoch %d", name, ckpt, start)
    done = 0
    for epoch in range(start, config.epochs):
        if run.stop_after_epochs is not None and done >= run.stop_after_epochs:
            break
        model.train()
        dataset.epoch = epoch
        sums: dict[str, float] = {}
        t0 = time.perf_counter()
        bar = tqdm(
            epoch_batches(len(dataset), steps, config.batch_size, config.seed, epoch),
            desc=f"{name} epoch {epoch + 1}/{config.epochs}",
            disable=not run.progress,
            leave=False,
        )
        for step, idx in enumerate(bar):
            batch = collate([dataset[i] for i in idx])
            pred = model(batch["image"].to(dev))
            loss, parts = loss_fn(pred, batch["pose"].to(dev))
            if not torch.isfinite(loss):
                raise FloatingPointError(
                    f"{name}: loss is {loss.item()} at epoch {epoch + 1} step {step + 1} "
                    f"({parts}); lower lr. Nothing was saved for this epoch."
                )
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            for k, v in parts.items():
                sums[k] = sums.get(k, 0.0) + v
            bar.set_postfix(lx=f"{parts['lx']:.2f}", lq=f"{parts['lq']:.3f}")
        bar.close()
        # no wall time in the history: it is saved with the model, and equal configurations must
        # give equal artefacts (the run's timings are in run_timings.csv)
        entry = {
            "epoch": epoch + 1,
            "steps": steps,
            **{k: v / steps for k, v in sums.items()},
            "s_x_end": float(loss_fn.s_x.detach()),
            "s_q_end": float(loss_fn.s_q.detach()),
        }
        history.append(entry)
        log.info(
            "%s epoch %d/%d: loss %.3f (Lx %.2f m, Lq %.4f) in %.0f s",
            name,
            epoch + 1,
            config.epochs,
            entry["loss"],
            entry["lx"],
            entry["lq"],
            time.perf_counter() - t0,
        )
        if ckpt is not None:
            save_atomic(
                {
                    "fingerprint": fp,
                    "epoch": epoch,
                    "model": model.state_dict(),
                    "loss": loss_fn.state_dict(),
                    "optimizer": optimiser.state_dict(),
                    "rng": rng_state(),
                    "history": history,
                },
                ckpt,
            )
        done += 1
    if config.bn_recalibration_batches:
        # the crops of the last epoch, as an uninterrupted run has them: a run resumed from a
        # finished checkpoint trains no epoch and would otherwise recalibrate on epoch 0's crops
        dataset.epoch = config.epochs - 1
        batches = (int(config.bn_recalibration_batches), config.batch_size)
        recalibrate_batchnorm(model, dataset, batches, config.seed, dev)
    model.eval().to("cpu")
    loss_fn.to("cpu")
    return model, loss_fn, history


@torch.no_grad()
def recalibrate_batchnorm(
    model: nn.Module, dataset: PoseFrameDataset, batches: tuple[int, int], seed: int = 0, device: Any = "cpu"
) -> None:
    """Re-estimate every BatchNorm layer's running statistics as the plain average over
    ``batches = (count, batch size)`` training batches (no gradient, weights unchanged). With the
    study's momentum 0.01 (TF 0.99) the running statistics need a few hundred steps to forget their
    initial (0, 1); a short run
    would otherwise be evaluated with statistics that are not its features'. Deterministic
    (seeded batch order, the dataset's seeded crops); the global random state is left untouched."""
    norms = [m for m in model.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]
    count, batch_size = batches
    if not norms or count <= 0:
        return
    saved = [(m, m.momentum) for m in norms]
    for m in norms:
        m.reset_running_stats()
        m.momentum = None  # cumulative moving average
    model.train()
    state = torch.get_rng_state()
    for idx in epoch_batches(len(dataset), count, batch_size, seed, 1_000_000):
        model(collate([dataset[i] for i in idx])["image"].to(device))
    torch.set_rng_state(state)
    for m, momentum in saved:
        m.momentum = momentum
    model.eval()


@torch.no_grad()
def predict_poses(
    model: nn.Module,
    dataset: PoseFrameDataset,
    batch_size: int = 32,
    device: str | None = None,
    progress: str | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``(N, 7)`` predicted poses (quaternions normalised, ``qw >= 0``) and the masked fraction of
    every input crop, in the dataset's order; ``progress``: a progress bar with this label."""
    dev = resolve_device(device)
    model.eval().to(dev)
    preds, fractions = [], []
    starts = range(0, len(dataset), batch_size)
    for s in tqdm(starts, desc=progress, disable=not progress, leave=False):
        batch = collate([dataset[i] for i in range(s, min(s + batch_size, len(dataset)))])
        preds.append(model(batch["image"].to(dev)).double().cpu().numpy())
        fractions.append(batch["masked_fraction"].numpy())
    model.to("cpu")
    if not preds:
        return np.zeros((0, 7)), np.zeros(0)
    out = np.concatenate(preds)
    q = out[:, 3:]
    q = q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-12)
    out[:, 3:] = np.where(q[:, :1] < 0, -q, q)
    return out, np.concatenate(fractions)
