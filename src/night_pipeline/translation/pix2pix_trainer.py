"""Training core of pix2pix, shared by the patch and the global translator.

The maths is that of the reference implementation (Isola et al.; ``pix2pix_model.py``): per step the generator
runs once; the discriminator is updated on ``(A, G(A).detach())`` then ``(A, B)`` with
``0.5 * (BCE(fake, 0) + BCE(real, 1))``; then, with the discriminator frozen, the generator is updated on
``BCE(D(A, G(A)), 1) + lambda * L1(G(A), B)``. Adam(lr, (beta1, 0.999)) for both, weights N(0, 0.02).

What differs from the reference is speed and bookkeeping, not the maths (``benchmarks/pix2pix_step.py``
checks the losses agree): fused Adam (one pass over parameters, gradients and moments instead of a loop of
element-wise kernels per tensor; the largest saving at batch 1, where the optimiser step of the 42 M-parameter
U-Net costs about a third of the step) and requires-grad toggled only when it changes. Channels-last layout
is an option (``channels_last``, off by default: slower on CPU in the benchmark); a layout-independent dropout
keeps the random masks the same with it. The schedule gives every epoch a positive rate
(:mod:`night_pipeline.translation.schedule`); a checkpoint after every epoch holds models, optimisers,
schedulers, the epoch, the loss history and all random states, written atomically, and :meth:`fit` resumes
from it after a kill.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pandas as pd
import torch
import torch.nn.functional as F
from tqdm.auto import tqdm

from night_pipeline.models import PatchGANDiscriminator, UnetGenerator, init_weights
from night_pipeline.training import RunOptions, load_checkpoint, rng_state, save_atomic, set_rng_state
from night_pipeline.translation.augment import jitter_flip_pairs
from night_pipeline.translation.schedule import make_scheduler

logger = logging.getLogger(__name__)

CHECKPOINT_FILE = "checkpoint.pt"
LOSS_COLUMNS = [
    "epoch",
    "lr",
    "loss_D",
    "loss_D_real",
    "loss_D_fake",
    "loss_G",
    "loss_G_GAN",
    "loss_G_L1",
    "steps",
]  # no wall time: the same configuration gives the same table (run_timings.csv has the node's time)


def fork_devices(device: torch.device) -> list[int]:
    return [device.index or 0] if device.type == "cuda" else []


def make_adam(params, lr: float, beta1: float, fused: bool) -> torch.optim.Adam:
    kwargs = {"fused": True} if fused else {}
    return torch.optim.Adam(params, lr=lr, betas=(beta1, 0.999), **kwargs)


@dataclass(frozen=True)
class Pix2PixConfig:
    """What one pix2pix run learns with.

    ``in_channels``, ``out_channels``: image channels (1 for the thesis's grayscale frames). ``depth``:
    U-Net down-samplings (7 for 128 px). ``ngf``, ``ndf``: generator and discriminator widths;
    ``n_layers_d``: PatchGAN layers (3: 70x70). ``use_dropout``: dropout 0.5 in the U-Net's inner
    blocks. ``lambda_l1``: weight of the L1 term (100). ``lr``, ``beta1``: Adam. ``n_epochs``,
    ``n_epochs_decay``: the schedule. ``batch_size``; ``load_size`` (resize before a random crop back,
    None: no jitter) and ``flip``: augmentation. ``seed``: weights, data order, augmentation and
    dropout. ``channels_last``, ``fused_adam``: speed options that keep the maths.
    """

    in_channels: int = 1
    out_channels: int = 1
    depth: int = 7
    ngf: int = 64
    ndf: int = 64
    n_layers_d: int = 3
    use_dropout: bool = True
    lambda_l1: float = 100.0
    lr: float = 2e-4
    beta1: float = 0.5
    n_epochs: int = 200
    n_epochs_decay: int = 200
    batch_size: int = 1
    load_size: int | None = None
    flip: bool = True
    seed: int = 0
    channels_last: bool = False
    fused_adam: bool = True


class Pix2PixTrainer:
    """Generator, discriminator, optimisers and schedulers of one pix2pix run (``config``) on ``device``."""

    def __init__(self, config: Pix2PixConfig = Pix2PixConfig(), device: torch.device | str = "cpu") -> None:  # noqa: B008
        c = self.config = config
        self.device = torch.device(device)
        self.memory_format = torch.channels_last if c.channels_last else torch.contiguous_format
        with torch.random.fork_rng(devices=fork_devices(self.device)):
            torch.manual_seed(int(c.seed))
            self.G = init_weights(UnetGenerator(c.in_channels, c.out_channels, c.depth, c.ngf, c.use_dropout))
            self.D = init_weights(PatchGANDiscriminator(c.in_channels + c.out_channels, c.ndf, c.n_layers_d))
        self.G.to(self.device, memory_format=self.memory_format)
        self.D.to(self.device, memory_format=self.memory_format)
        self.opt_G = make_adam(self.G.parameters(), c.lr, c.beta1, c.fused_adam)
        self.opt_D = make_adam(self.D.parameters(), c.lr, c.beta1, c.fused_adam)
        self.sched_G = make_scheduler(self.opt_G, int(c.n_epochs), int(c.n_epochs_decay))
        self.sched_D = make_scheduler(self.opt_D, int(c.n_epochs), int(c.n_epochs_decay))
        self.epoch = 0
        self.history: list[dict[str, float]] = []
        self._d_requires_grad = True

    # --- one step ----------------------------------------------------------------------------------------
    def _set_d_requires_grad(self, flag: bool) -> None:
        if self._d_requires_grad != flag:
            for p in self.D.parameters():
                p.requires_grad_(flag)
            self._d_requires_grad = flag

    def prepare(self, x: torch.Tensor) -> torch.Tensor:
        return x.to(self.device, non_blocking=True).contiguous(memory_format=self.memory_format)

    def train_step(self, real_a: torch.Tensor, real_b: torch.Tensor) -> dict[str, torch.Tensor]:
        """One optimisation step on a batch (N, C, H, W) in [-1, 1]; returns the detached losses."""
        self.G.train()
        self.D.train()
        fake_b = self.G(real_a)
        # discriminator: fake (detached) first, then real, as the reference does (BatchNorm statistics)
        self._set_d_requires_grad(True)
        self.opt_D.zero_grad(set_to_none=True)
        pred_fake = self.D(torch.cat((real_a, fake_b.detach()), 1))
        loss_d_fake = F.binary_cross_entropy_with_logits(pred_fake, torch.zeros_like(pred_fake))
        pred_real = self.D(torch.cat((real_a, real_b), 1))
        loss_d_real = F.binary_cross_entropy_with_logits(pred_real, torch.ones_like(pred_real))
        loss_d = (loss_d_fake + loss_d_real) * 0.5
        loss_d.backward()
        self.opt_D.step()
        # generator, against the updated discriminator
        self._set_d_requires_grad(False)
        self.opt_G.zero_grad(set_to_none=True)
        pred_fake = self.D(torch.cat((real_a, fake_b), 1))
        loss_g_gan = F.binary_cross_entropy_with_logits(pred_fake, torch.ones_like(pred_fake))
        loss_g_l1 = F.l1_loss(fake_b, real_b) * float(self.config.lambda_l1)
        loss_g = loss_g_gan + loss_g_l1
        loss_g.backward()
        self.opt_G.step()
        return {
            "loss_D": loss_d.detach(),
            "loss_D_real": loss_d_real.detach(),
            "loss_D_fake": loss_d_fake.detach(),
            "loss_G": loss_g.detach(),
            "loss_G_GAN": loss_g_gan.detach(),
            "loss_G_L1": loss_g_l1.detach(),
        }

    # --- state -------------------------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {
            "epoch": self.epoch,
            "G": self.G.state_dict(),
            "D": self.D.state_dict(),
            "opt_G": self.opt_G.state_dict(),
            "opt_D": self.opt_D.state_dict(),
            "sched_G": self.sched_G.state_dict(),
            "sched_D": self.sched_D.state_dict(),
            "history": list(self.history),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.G.load_state_dict(state["G"])
        self.D.load_state_dict(state["D"])
        self.opt_G.load_state_dict(state["opt_G"])
        self.opt_D.load_state_dict(state["opt_D"])
        self.sched_G.load_state_dict(state["sched_G"])
        self.sched_D.load_state_dict(state["sched_D"])
        self.epoch = int(state["epoch"])
        self.history = list(state["history"])

    # --- the loop ----------------------------------------------------------------------------------------
    def fit(
        self,
        night: torch.Tensor,
        day: torch.Tensor,
        run: RunOptions = RunOptions(progress=False),  # noqa: B008  (frozen: a shared default is safe)
        fingerprint: str = "",
        on_step: Callable[[int, int], None] | None = None,
    ) -> pd.DataFrame:
        """Train on paired tensors (N, C, H, W) in [-1, 1] (kept on CPU; batches move to the device).

        With ``run.checkpoint_dir`` a checkpoint is written after every epoch and, when one with the same
        ``fingerprint`` (parameters + data) is there, training resumes after its last epoch. ``on_step(epoch,
        step)`` is called after every step (tests use it to simulate a kill).
        Returns the per-epoch loss table.
        """
        n_total = int(self.config.n_epochs) + int(self.config.n_epochs_decay)
        ckpt_path = run.checkpoint_path(CHECKPOINT_FILE)
        resumed = (
            load_checkpoint(ckpt_path, fingerprint, self.device, parameter="translation.checkpoint_dir")
            if run.resume
            else None
        )
        n, batch_size = night.shape[0], int(self.config.batch_size)
        with torch.random.fork_rng(devices=fork_devices(self.device)):
            data_gen = torch.Generator()
            if resumed is not None:
                self.load_state_dict(resumed["trainer"])
                set_rng_state(resumed["rng"])
                data_gen.set_state(resumed["rng"]["data"])
                logger.info("Resuming pix2pix from %s after epoch %d of %d", ckpt_path, self.epoch, n_total)
            else:
                torch.manual_seed(int(self.config.seed) + 1)
                data_gen.manual_seed(int(self.config.seed) + 2)
            epochs = range(self.epoch, n_total)
            bar = tqdm(
                epochs,
                desc="pix2pix",
                unit="epoch",
                disable=not run.progress,
                initial=self.epoch,
                total=n_total,
            )
            for epoch in bar:
                lr = self.opt_G.param_groups[0]["lr"]
                order = torch.randperm(n, generator=data_gen)
                sums: dict[str, torch.Tensor] = {}
                steps = 0
                for step, start in enumerate(range(0, n, batch_size)):
                    idx = order[start : start + batch_size]
                    a, b = jitter_flip_pairs(
                        night[idx], day[idx], self.config.load_size, self.config.flip, data_gen
                    )
                    losses = self.train_step(self.prepare(a), self.prepare(b))
                    for k, v in losses.items():
                        sums[k] = sums.get(k, 0.0) + v
                    steps += 1
                    if on_step is not None:
                        on_step(epoch, step)
                self.sched_G.step()
                self.sched_D.step()
                row = {
                    "epoch": epoch,
                    "lr": lr,
                    **{k: float(v) / steps for k, v in sums.items()},
                    "steps": steps,
                }
                self.history.append(row)
                self.epoch = epoch + 1
                bar.set_postfix(loss_G_L1=f"{row['loss_G_L1']:.3f}", loss_D=f"{row['loss_D']:.3f}")
                if ckpt_path is not None:
                    rng = {**rng_state(), "data": data_gen.get_state()}
                    save_atomic(
                        {"fingerprint": fingerprint, "trainer": self.state_dict(), "rng": rng}, ckpt_path
                    )
        return self.loss_table()

    def loss_table(self) -> pd.DataFrame:
        return pd.DataFrame(self.history, columns=LOSS_COLUMNS)
