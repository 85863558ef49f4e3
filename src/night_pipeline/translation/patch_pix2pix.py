"""The thesis's method: pix2pix on paired 128x128 night/day traffic-sign patches, one channel in and out.

Parameters (``DEFAULTS``; the thesis values): U-Net depth from ``image_size`` (7 for 128), ``ngf`` 64, 70x70
PatchGAN with ``ndf`` 64, lambda_L1 100, Adam 2e-4 / beta1 0.5, 200 + 200 epochs, batch 1, no rescaling of the
crops (``load_size: null``) and random horizontal flips applied to both sides of a pair.

Inference runs the generator in eval mode (dropout off, BatchNorm running statistics) by default;
``inference_mode: train`` reproduces the pix2pix paper's test-time behaviour (dropout and batch statistics on,
one image per batch so an output does not depend on its neighbours). Either way the seed (``convert(seed=)``,
default the translator's seed) makes the output repeatable, and the model's statistics are left untouched.
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pandas as pd
import torch

from night_pipeline.checkpoints import load_state, read_checkpoint
from night_pipeline.models import UnetGenerator, check_unet_input_size, unet_depth_for
from night_pipeline.training import RunOptions, save_atomic, torch_threads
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
from night_pipeline.translation.pix2pix_trainer import Pix2PixConfig, Pix2PixTrainer, fork_devices

WEIGHTS_FILE = "generator.pt"
TRAINER_KEYS = (
    "ngf",
    "ndf",
    "n_layers_d",
    "use_dropout",
    "lambda_l1",
    "lr",
    "beta1",
    "n_epochs",
    "n_epochs_decay",
    "batch_size",
    "load_size",
    "flip",
    "channels_last",
    "fused_adam",
)


class PatchPix2Pix(Translator):
    name: ClassVar[str] = "patch_pix2pix"
    requires_pairs: ClassVar[bool] = True
    trainable: ClassVar[bool] = True
    DEFAULTS: ClassVar[dict[str, Any]] = {
        "image_size": 128,  # patch side in px; with depth null the U-Net depth is log2 of it
        "channels": 1,  # 1 grayscale, 3 RGB (in and out)
        "depth": None,  # U-Net down-samplings; null: follows the size (7 for 128)
        "ngf": 64,
        "ndf": 64,
        "n_layers_d": 3,  # 3: the 70x70 PatchGAN
        "use_dropout": True,
        "lambda_l1": 100.0,
        "lr": 0.0002,
        "beta1": 0.5,
        "n_epochs": 200,  # at the base rate
        "n_epochs_decay": 200,  # decaying linearly towards zero (every epoch positive)
        "batch_size": 1,
        "load_size": None,  # jitter: resize to this then random-crop back; null: no rescaling
        "flip": True,
        "inference_mode": "eval",  # eval | train (pix2pix paper: dropout and batch statistics on)
        "inference_batch_size": 32,
        "channels_last": False,  # speed options that keep the maths (see benchmarks/pix2pix_step.py)
        "fused_adam": True,
        "num_threads": None,  # torch intra-op threads during fit/convert; null: torch's default
    }

    def __init__(self, params=None, device="auto", seed=0) -> None:
        super().__init__(params, device, seed)
        self.generator: UnetGenerator | None = None
        self.trainer: Pix2PixTrainer | None = None

    # --- sizes -------------------------------------------------------------------------------------------
    def model_size(self) -> tuple[int, int]:
        """(height, width) the network is trained on."""
        s = int(self.params["image_size"])
        return s, s

    def model_depth(self) -> int:
        h, w = self.model_size()
        depth = self.params["depth"]
        return int(depth) if depth is not None else unet_depth_for(h, w)

    def validate_params(self) -> None:
        h, w = self.model_size()
        check_unet_input_size(h, w, self.model_depth())
        if self.params["inference_mode"] not in ("eval", "train"):
            raise ValueError(
                f"{self.name}: inference_mode must be 'eval' or 'train', "
                f"got {self.params['inference_mode']!r}"
            )
        if self.params["channels"] not in (1, 3):
            raise ValueError(f"{self.name}: channels must be 1 or 3, got {self.params['channels']}")
        if self.params["n_epochs"] < 0 or self.params["n_epochs_decay"] < 0:
            raise ValueError(f"{self.name}: n_epochs and n_epochs_decay must be >= 0")

    # --- pre/post-processing hooks (the global translator resizes or pads whole frames) -------------------
    def _to_model(self, images: list[np.ndarray], what: str) -> list[np.ndarray]:
        h, w = self.model_size()
        for i, img in enumerate(images):
            if img.shape[:2] != (h, w):
                raise ValueError(
                    f"{self.name}: {what}[{i}] is {img.shape[0]}x{img.shape[1]} (height x width) but "
                    f"the translator takes {h}x{w} patches (parameter image_size={h})"
                )
        return images

    def _from_model(self, outputs: list[np.ndarray], originals: list[np.ndarray]) -> list[np.ndarray]:
        return outputs

    def _check_channels(self, images: list[np.ndarray], what: str) -> None:
        c = self.params["channels"]
        for i, img in enumerate(images):
            if channels_of(img) != c:
                raise ValueError(
                    f"{self.name}: {what}[{i}] has {channels_of(img)} channel(s), parameter channels is {c}"
                )

    # --- fit ---------------------------------------------------------------------------------------------
    def _new_trainer(self) -> Pix2PixTrainer:
        p, c = self.params, self.params["channels"]
        given = {f.name: p[f.name] for f in fields(Pix2PixConfig) if f.name in p}
        derived = {"in_channels": c, "out_channels": c, "depth": self.model_depth(), "seed": self.seed}
        return Pix2PixTrainer(Pix2PixConfig(**{**given, **derived}), self.device)

    def fit(
        self,
        night: Images,
        day: Images,
        checkpoint_dir: str | Path | None = None,
        progress: bool = False,
        on_step=None,
    ) -> pd.DataFrame:
        """Train on pixel-aligned pairs; returns the per-epoch loss table (see ``LOSS_COLUMNS``).

        ``checkpoint_dir``: a checkpoint after every epoch, and resumption from it. ``on_step(epoch, step)``:
        called after every step (for tests).
        """
        night_l, day_l = self._check_fit_inputs(night, day)
        self._check_channels(night_l, "night")
        self._check_channels(day_l, "day")
        night_m, day_m = self._to_model(night_l, "night"), self._to_model(day_l, "day")
        c = self.params["channels"]
        fp = fingerprint(self.name, self.params, self.seed, night_m, day_m)
        with torch_threads(self.params["num_threads"]):
            self.trainer = self._new_trainer()
            run = RunOptions(checkpoint_dir=checkpoint_dir, progress=progress)
            table = self.trainer.fit(to_tensor(night_m, c), to_tensor(day_m, c), run, fp, on_step)
        self.generator = self.trainer.G
        self.fitted = True
        return table

    # --- convert -----------------------------------------------------------------------------------------
    def _generate(self, x: torch.Tensor, seed: int) -> torch.Tensor:
        g = self.generator
        assert g is not None
        mf = torch.channels_last if self.params["channels_last"] else torch.contiguous_format
        bs = max(1, int(self.params["inference_batch_size"]))
        out = []
        with torch.random.fork_rng(devices=fork_devices(self.device)):
            torch.manual_seed(seed)
            if self.params["inference_mode"] == "eval":
                was_training = g.training
                g.eval()
                with torch.inference_mode():
                    for start in range(0, x.shape[0], bs):
                        batch = x[start : start + bs].to(self.device).contiguous(memory_format=mf)
                        out.append(g(batch).float().cpu())
                g.train(was_training)
            else:
                buffers = {k: v.clone() for k, v in g.named_buffers()}
                g.train()
                try:
                    with torch.no_grad():
                        for i in range(x.shape[0]):
                            out.append(
                                g(x[i : i + 1].to(self.device).contiguous(memory_format=mf)).float().cpu()
                            )
                finally:
                    with torch.no_grad():
                        for k, v in g.named_buffers():
                            v.copy_(buffers[k])
        return torch.cat(out, 0)

    def convert(self, images: Images, seed: int | None = None) -> Images:
        """Night uint8 patches -> day uint8 patches of the same shape (a batch array or a list)."""
        self._require_fitted()
        items = as_image_list(images, "images")
        if not items:
            return like_input([], images)
        self._check_channels(items, "images")
        model_in = self._to_model(items, "images")
        gray_2d = model_in[0].ndim == 2
        with torch_threads(self.params["num_threads"]):
            y = self._generate(
                to_tensor(model_in, self.params["channels"]), self.seed if seed is None else seed
            )
        return like_input(self._from_model(from_tensor(y, gray_2d), items), images)

    # --- save / load -------------------------------------------------------------------------------------
    def _meta_state(self) -> dict[str, Any]:
        return {"depth": self.model_depth(), "weights": WEIGHTS_FILE}

    def _save_state(self, path: Path) -> None:
        self._require_fitted()
        assert self.generator is not None
        state = {k: v.detach().cpu().contiguous() for k, v in self.generator.state_dict().items()}
        save_atomic(state, path / WEIGHTS_FILE)

    def _load_state(self, path: Path, state: dict[str, Any]) -> None:
        c = self.params["channels"]
        g = UnetGenerator(
            c, c, int(state.get("depth", self.model_depth())), self.params["ngf"], self.params["use_dropout"]
        )
        what = f"the {self.name} translator saved under {path}"  # the catalog's {protocol}.translators
        load_state(g, read_checkpoint(path / WEIGHTS_FILE, what), path / WEIGHTS_FILE, what)
        mf = torch.channels_last if self.params["channels_last"] else torch.contiguous_format
        self.generator = g.to(self.device, memory_format=mf)
