"""Histogram matching of night to day fitted on the training pairs: one global tone curve (a 256-entry LUT
per channel) applied to every night image.

``fit_mode: cdf`` (default) pools the histograms of all night and all day training images and maps each night
grey level to the day level at the same quantile — the monotone curve that turns the pooled night
distribution into the pooled day one; on a single pair it is exactly
``skimage.exposure.match_histograms``. ``fit_mode: least_squares`` uses the pixel alignment of the pairs:
each level maps to the mean day value of the night pixels at that level, the curve with the smallest squared
error on the training pairs (levels never seen are interpolated).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pandas as pd

from night_pipeline.translation.base import Images, Translator, as_image_list, channels_of, like_input


def cdf_lut(night_counts: np.ndarray, day_counts: np.ndarray) -> np.ndarray:
    """LUT (256 floats) mapping night levels to day levels by quantile (as skimage's match_histograms)."""
    levels = np.arange(256, dtype=np.float64)
    src_present = night_counts > 0
    tmpl_present = day_counts > 0
    src_q = np.cumsum(night_counts[src_present]) / night_counts.sum()
    tmpl_q = np.cumsum(day_counts[tmpl_present]) / day_counts.sum()
    mapped = np.interp(src_q, tmpl_q, levels[tmpl_present])
    # levels absent from the night training set: interpolate between the neighbours that were present
    return np.interp(levels, levels[src_present], mapped)


def least_squares_lut(night_px: np.ndarray, day_px: np.ndarray) -> np.ndarray:
    counts = np.bincount(night_px, minlength=256).astype(np.float64)
    sums = np.bincount(night_px, weights=day_px.astype(np.float64), minlength=256)
    levels = np.arange(256, dtype=np.float64)
    seen = counts > 0
    return np.interp(levels, levels[seen], sums[seen] / counts[seen])


class HistogramMatching(Translator):
    name: ClassVar[str] = "histogram_matching"
    requires_pairs: ClassVar[bool] = True
    fits_on: ClassVar[tuple[str, ...]] = ("patch_pairs", "frame_pairs")
    DEFAULTS: ClassVar[dict[str, Any]] = {"fit_mode": "cdf"}  # cdf | least_squares

    def __init__(self, params=None, device="auto", seed=0) -> None:
        super().__init__(params, device, seed)
        self.lut: np.ndarray | None = None  # (C, 256) uint8

    def validate_params(self) -> None:
        if self.params["fit_mode"] not in ("cdf", "least_squares"):
            raise ValueError(
                f"{self.name}: fit_mode must be 'cdf' or 'least_squares', got {self.params['fit_mode']!r}"
            )

    def fit(
        self, night: Images, day: Images, checkpoint_dir: str | Path | None = None, progress: bool = False
    ) -> pd.DataFrame:
        """Fit the tone curve; returns one row with the mean absolute error on the pairs before and after."""
        night_l, day_l = self._check_fit_inputs(night, day)
        c = channels_of(night_l[0])
        if any(channels_of(img) != c for img in night_l + day_l):
            raise ValueError(f"{self.name}: all training images need {c} channel(s)")
        luts = []
        for ch in range(c):
            n_px = np.concatenate([(img if img.ndim == 2 else img[:, :, ch]).ravel() for img in night_l])
            d_px = np.concatenate([(img if img.ndim == 2 else img[:, :, ch]).ravel() for img in day_l])
            if self.params["fit_mode"] == "cdf":
                lut = cdf_lut(np.bincount(n_px, minlength=256), np.bincount(d_px, minlength=256))
            else:
                lut = least_squares_lut(n_px, d_px)
            luts.append(np.clip(np.rint(lut), 0, 255).astype(np.uint8))
        self.lut = np.stack(luts)
        self.fitted = True
        before = np.mean([np.abs(a.astype(np.int16) - b).mean() for a, b in zip(night_l, day_l, strict=True)])
        after = np.mean(
            [np.abs(self._apply(a).astype(np.int16) - b).mean() for a, b in zip(night_l, day_l, strict=True)]
        )
        return pd.DataFrame(
            [{"epoch": 0, "train_mae_before": float(before), "train_mae_after": float(after)}]
        )

    def _apply(self, img: np.ndarray) -> np.ndarray:
        assert self.lut is not None
        if img.ndim == 2:
            return self.lut[0][img]
        if img.shape[2] != self.lut.shape[0]:
            raise ValueError(f"{self.name}: fitted on {self.lut.shape[0]}-channel images, got {img.shape[2]}")
        return np.stack([self.lut[ch][img[:, :, ch]] for ch in range(img.shape[2])], axis=2)

    def convert(self, images: Images, seed: int | None = None) -> Images:
        self._require_fitted()
        items = as_image_list(images, "images")
        return like_input([self._apply(img) for img in items], images)

    def _meta_state(self) -> dict[str, Any]:
        return {"lut": None if self.lut is None else self.lut.tolist()}

    def _load_state(self, path: Path, state: dict[str, Any]) -> None:
        self.lut = None if state.get("lut") is None else np.asarray(state["lut"], dtype=np.uint8)
