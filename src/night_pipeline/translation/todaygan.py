"""Unpaired ToDayGAN-style night-to-day model (Anoosheh et al. 2019, after ComboGAN / CycleGAN).

Two-domain generator (an encoder and a decoder per domain, residual blocks,
:class:`~night_pipeline.models.TwoDomainGenerator`); per domain a discriminator with a luminance and a
gradient
branch emitting logits from several layers (:class:`~night_pipeline.models.LuminanceGradientDiscriminator`;
ToDayGAN's blurred-colour branch collapses into the luminance branch for one-channel frames). Losses: the
relativistic least-squares GAN loss and the SmoothL1 cycle loss x ``lambda_cycle`` (10); the discriminators
see fakes through an image pool of 50. As in the reference each step updates the generators first, then the
discriminators. Frames are resized to ``frame_size`` = [width, height] (multiples of 4) for training and
conversion, and converted frames are resized back. Same schedule, checkpoints and resumption as pix2pix.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, ClassVar

import cv2
import numpy as np
import pandas as pd
import torch
from tqdm.auto import tqdm

from night_pipeline.checkpoints import load_state, read_checkpoint
from night_pipeline.models import LuminanceGradientDiscriminator, TwoDomainGenerator, init_weights
from night_pipeline.models.todaygan_generator import DAY, NIGHT
from night_pipeline.training import load_checkpoint, rng_state, save_atomic, set_rng_state, torch_threads
from night_pipeline.translation.augment import jitter_flip_pairs
from night_pipeline.translation.base import (
    Images,
    Translator,
    as_image_list,
    channels_of,
    fingerprint,
    from_tensor,
    like_input,
    to_tensor,
)
from night_pipeline.translation.image_pool import ImagePool
from night_pipeline.translation.losses import cycle_loss, relativistic_lsgan_d_loss, relativistic_lsgan_g_loss
from night_pipeline.translation.pix2pix_trainer import CHECKPOINT_FILE, fork_devices
from night_pipeline.translation.schedule import make_scheduler

logger = logging.getLogger(__name__)
WEIGHTS_FILE = "generator.pt"
LOSS_COLUMNS = [
    "epoch",
    "lr",
    "loss_D_day",
    "loss_D_night",
    "loss_G_day",
    "loss_G_night",
    "loss_cycle",
    "steps",
]  # no wall time: the same configuration gives the same table (run_timings.csv has the node's time)


def sample_order(n_items: int, n_needed: int, generator: torch.Generator) -> torch.Tensor:
    """``n_needed`` indices into ``n_items``: whole random permutations, concatenated and cut, so every item
    is drawn once before any is drawn twice."""
    parts, total = [], 0
    while total < n_needed:
        parts.append(torch.randperm(n_items, generator=generator))
        total += n_items
    return torch.cat(parts)[:n_needed]


class ToDayGAN(Translator):
    name: ClassVar[str] = "todaygan"
    requires_pairs: ClassVar[bool] = False
    trainable: ClassVar[bool] = True
    fits_on: ClassVar[tuple[str, ...]] = ("unpaired_frames",)
    DEFAULTS: ClassVar[dict[str, Any]] = {
        "frame_size": [256, 256],  # [width, height]; multiples of 4
        "channels": 1,
        "ngf": 64,
        "ndf": 64,
        "n_blocks": 9,  # residual blocks, split 4 encoder / 5 decoder
        "n_layers_d": 4,
        "n_outputs_d": 3,  # discriminator layers emitting logits
        "lambda_cycle": 10.0,
        "pool_size": 50,
        "lr": 0.0002,
        "beta1": 0.5,
        "n_epochs": 100,
        "n_epochs_decay": 100,
        "batch_size": 1,
        "flip": True,
        "inference_batch_size": 4,
        "steps_per_epoch": None,  # null: max(night, day frames) / batch_size; else frames drawn at random
        "num_threads": None,
    }

    def __init__(self, params=None, device="auto", seed=0) -> None:
        super().__init__(params, device, seed)
        self.G: TwoDomainGenerator | None = None  # built by fit or load: construction only validates
        self.D: torch.nn.ModuleList | None = None
        self.history: list[dict[str, float]] = []

    def _build_generator(self) -> TwoDomainGenerator:
        c = self.params["channels"]
        with torch.random.fork_rng(devices=fork_devices(self.device)):
            torch.manual_seed(self.seed)
            g = init_weights(TwoDomainGenerator(c, self.params["ngf"], self.params["n_blocks"]))
        return g.to(self.device)

    def validate_params(self) -> None:
        width, height = (int(v) for v in self.params["frame_size"])
        if width % 4 or height % 4 or width < 16 or height < 16:
            raise ValueError(
                f"{self.name}: frame_size {width}x{height} (width x height) must be multiples of 4 "
                f"and at least 16 (two stride-2 down-samplings)"
            )
        if self.params["channels"] not in (1, 3):
            raise ValueError(f"{self.name}: channels must be 1 or 3, got {self.params['channels']}")

    def _resize(self, images: list[np.ndarray], what: str) -> list[np.ndarray]:
        width, height = (int(v) for v in self.params["frame_size"])
        out = []
        for i, img in enumerate(images):
            if channels_of(img) != self.params["channels"]:
                raise ValueError(
                    f"{self.name}: {what}[{i}] has {channels_of(img)} channel(s), parameter "
                    f"channels is {self.params['channels']}"
                )
            res = (
                img
                if img.shape[:2] == (height, width)
                else cv2.resize(img, (width, height), interpolation=cv2.INTER_AREA)
            )
            out.append(res[:, :, None] if img.ndim == 3 and res.ndim == 2 else res)
        return out

    # --- training ----------------------------------------------------------------------------------------
    def _train_step(self, real_n, real_d, opt_g, opt_d, pools) -> dict[str, torch.Tensor]:
        g, d = self.G, self.D
        assert g is not None and d is not None
        for p in d.parameters():
            p.requires_grad_(False)
        opt_g.zero_grad(set_to_none=True)
        fake_d = g(real_n, NIGHT, DAY)
        fake_n = g(real_d, DAY, NIGHT)
        with torch.no_grad():
            pred_real_d, pred_real_n = d[DAY](real_d), d[NIGHT](real_n)
        loss_g_day = relativistic_lsgan_g_loss(pred_real_d, d[DAY](fake_d))
        loss_g_night = relativistic_lsgan_g_loss(pred_real_n, d[NIGHT](fake_n))
        loss_cyc = cycle_loss(g(fake_d, DAY, NIGHT), real_n, self.params["lambda_cycle"]) + cycle_loss(
            g(fake_n, NIGHT, DAY), real_d, self.params["lambda_cycle"]
        )
        (loss_g_day + loss_g_night + loss_cyc).backward()
        opt_g.step()
        for p in d.parameters():
            p.requires_grad_(True)
        opt_d.zero_grad(set_to_none=True)
        loss_d_day = relativistic_lsgan_d_loss(d[DAY](real_d), d[DAY](pools[DAY].query(fake_d)))
        loss_d_night = relativistic_lsgan_d_loss(d[NIGHT](real_n), d[NIGHT](pools[NIGHT].query(fake_n)))
        (loss_d_day + loss_d_night).backward()
        opt_d.step()
        return {
            "loss_D_day": loss_d_day.detach(),
            "loss_D_night": loss_d_night.detach(),
            "loss_G_day": loss_g_day.detach(),
            "loss_G_night": loss_g_night.detach(),
            "loss_cycle": loss_cyc.detach(),
        }

    def fit(
        self,
        night: Images,
        day: Images,
        checkpoint_dir: str | Path | None = None,
        progress: bool = False,
        on_step=None,
    ) -> pd.DataFrame:
        """Train on unpaired night and day frames (any counts and sizes); returns the per-epoch loss table."""
        night_l, day_l = self._check_fit_inputs(night, day)
        night_m, day_m = self._resize(night_l, "night"), self._resize(day_l, "day")
        p, c = self.params, self.params["channels"]
        fp = fingerprint(self.name, self.params, self.seed, night_m, day_m)
        night_t, day_t = to_tensor(night_m, c), to_tensor(day_m, c)
        self.G = self._build_generator()
        n_total = p["n_epochs"] + p["n_epochs_decay"]
        with torch_threads(p["num_threads"]), torch.random.fork_rng(devices=fork_devices(self.device)):
            torch.manual_seed(self.seed + 3)
            self.D = init_weights(
                torch.nn.ModuleList(
                    [
                        LuminanceGradientDiscriminator(c, p["ndf"], p["n_layers_d"], p["n_outputs_d"])
                        for _ in range(2)
                    ]
                )
            ).to(self.device)
            opt_g = torch.optim.Adam(self.G.parameters(), lr=p["lr"], betas=(p["beta1"], 0.999))
            opt_d = torch.optim.Adam(self.D.parameters(), lr=p["lr"], betas=(p["beta1"], 0.999))
            sched_g = make_scheduler(opt_g, p["n_epochs"], p["n_epochs_decay"])
            sched_d = make_scheduler(opt_d, p["n_epochs"], p["n_epochs_decay"])
            pools = [ImagePool(p["pool_size"], self.seed + 10 + k) for k in range(2)]
            data_gen = torch.Generator().manual_seed(self.seed + 2)
            torch.manual_seed(self.seed + 1)
            start_epoch, self.history = 0, []
            ckpt = Path(checkpoint_dir) / CHECKPOINT_FILE if checkpoint_dir is not None else None
            state = load_checkpoint(ckpt, fp, self.device, parameter="translation.checkpoint_dir")
            if state is not None:
                self.G.load_state_dict(state["G"])
                self.D.load_state_dict(state["D"])
                opt_g.load_state_dict(state["opt_G"])
                opt_d.load_state_dict(state["opt_D"])
                sched_g.load_state_dict(state["sched_G"])
                sched_d.load_state_dict(state["sched_D"])
                for pool, ps in zip(pools, state["pools"], strict=True):
                    pool.load_state_dict(ps, self.device)
                set_rng_state(state["rng"])
                data_gen.set_state(state["rng"]["data"])
                start_epoch, self.history = state["epoch"], list(state["history"])
                logger.info("Resuming ToDayGAN from %s after epoch %d of %d", ckpt, start_epoch, n_total)
            n_steps = p["steps_per_epoch"] or max(len(night_m), len(day_m)) // p["batch_size"] or 1
            bar = tqdm(
                range(start_epoch, n_total),
                desc="todaygan",
                unit="epoch",
                disable=not progress,
                initial=start_epoch,
                total=n_total,
            )
            for epoch in bar:
                lr = opt_g.param_groups[0]["lr"]
                order_n = sample_order(len(night_m), n_steps * p["batch_size"], data_gen)
                order_d = sample_order(len(day_m), n_steps * p["batch_size"], data_gen)
                sums: dict[str, torch.Tensor] = {}
                for step in range(n_steps):
                    sl = slice(step * p["batch_size"], (step + 1) * p["batch_size"])
                    a, _ = jitter_flip_pairs(
                        night_t[order_n[sl]], night_t[order_n[sl]], None, p["flip"], data_gen
                    )
                    b, _ = jitter_flip_pairs(
                        day_t[order_d[sl]], day_t[order_d[sl]], None, p["flip"], data_gen
                    )
                    losses = self._train_step(a.to(self.device), b.to(self.device), opt_g, opt_d, pools)
                    for k, v in losses.items():
                        sums[k] = sums.get(k, 0.0) + v
                    if on_step is not None:
                        on_step(epoch, step)
                sched_g.step()
                sched_d.step()
                row = {
                    "epoch": epoch,
                    "lr": lr,
                    **{k: float(v) / n_steps for k, v in sums.items()},
                    "steps": n_steps,
                }
                self.history.append(row)
                bar.set_postfix(loss_cycle=f"{row['loss_cycle']:.3f}")
                if ckpt is not None:
                    save_atomic(
                        {
                            "fingerprint": fp,
                            "epoch": epoch + 1,
                            "history": self.history,
                            "G": self.G.state_dict(),
                            "D": self.D.state_dict(),
                            "opt_G": opt_g.state_dict(),
                            "opt_D": opt_d.state_dict(),
                            "sched_G": sched_g.state_dict(),
                            "sched_D": sched_d.state_dict(),
                            "pools": [pool.state_dict() for pool in pools],
                            "rng": {**rng_state(), "data": data_gen.get_state()},
                        },
                        ckpt,
                    )
        self.fitted = True
        return pd.DataFrame(self.history, columns=LOSS_COLUMNS)

    # --- convert -----------------------------------------------------------------------------------------
    def convert(self, images: Images, seed: int | None = None) -> Images:
        """Night uint8 frames -> day uint8 frames of the same sizes (through ``frame_size``)."""
        self._require_fitted()
        assert self.G is not None
        items = as_image_list(images, "images")
        if not items:
            return like_input([], images)
        model_in = self._resize(items, "images")
        x = to_tensor(model_in, self.params["channels"])
        bs = max(1, int(self.params["inference_batch_size"]))
        outs = []
        with (
            torch_threads(self.params["num_threads"]),
            torch.random.fork_rng(devices=fork_devices(self.device)),
        ):
            torch.manual_seed(self.seed if seed is None else seed)
            self.G.eval()
            with torch.inference_mode():
                for s in range(0, x.shape[0], bs):
                    outs.append(self.G(x[s : s + bs].to(self.device), NIGHT, DAY).float().cpu())
            self.G.train()
        converted = from_tensor(torch.cat(outs), gray_2d=items[0].ndim == 2)
        result = []
        for out, orig in zip(converted, items, strict=True):
            res = (
                out
                if out.shape[:2] == orig.shape[:2]
                else cv2.resize(out, (orig.shape[1], orig.shape[0]), interpolation=cv2.INTER_LINEAR)
            )
            if orig.ndim == 3 and res.ndim == 2:
                res = res[:, :, None]
            result.append(res)
        return like_input(result, images)

    def _meta_state(self) -> dict[str, Any]:
        return {"weights": WEIGHTS_FILE}

    def _save_state(self, path: Path) -> None:
        self._require_fitted()
        assert self.G is not None
        save_atomic({k: v.detach().cpu() for k, v in self.G.state_dict().items()}, path / WEIGHTS_FILE)

    def _load_state(self, path: Path, state: dict[str, Any]) -> None:
        self.G = self._build_generator()
        what = f"the {self.name} translator saved under {path}"  # the catalog's {protocol}.translators
        weights = read_checkpoint(path / WEIGHTS_FILE, what, map_location=self.device)
        load_state(self.G, weights, path / WEIGHTS_FILE, what)
