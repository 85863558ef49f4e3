"""Contrast-limited adaptive histogram equalisation (OpenCV ``createCLAHE``) of the night image.

Grayscale images are equalised directly; RGB images on the L channel of CIE L*a*b*. Nothing to fit:
``fit`` only reports the mean absolute error on pairs when given them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import cv2
import numpy as np
import pandas as pd

from night_pipeline.translation.base import Images, Translator, as_image_list, like_input


def apply_clahe(img: np.ndarray, clip_limit: float, tile_grid_size: tuple[int, int]) -> np.ndarray:
    """CLAHE of a uint8 grayscale (H, W[, 1]) or RGB (H, W, 3) image."""
    clahe = cv2.createCLAHE(clipLimit=float(clip_limit), tileGridSize=tuple(int(t) for t in tile_grid_size))
    if img.ndim == 2:
        return clahe.apply(img)
    if img.shape[2] == 1:
        return clahe.apply(np.ascontiguousarray(img[:, :, 0]))[:, :, None]
    lab = cv2.cvtColor(img, cv2.COLOR_RGB2LAB)
    lab[:, :, 0] = clahe.apply(np.ascontiguousarray(lab[:, :, 0]))
    return cv2.cvtColor(lab, cv2.COLOR_LAB2RGB)


class Clahe(Translator):
    name: ClassVar[str] = "clahe"
    requires_pairs: ClassVar[bool] = False
    fits_on: ClassVar[tuple[str, ...]] = ("patch_pairs", "nothing")  # pairs only to report an error
    DEFAULTS: ClassVar[dict[str, Any]] = {"clip_limit": 2.0, "tile_grid_size": [8, 8]}

    def __init__(self, params=None, device="auto", seed=0) -> None:
        super().__init__(params, device, seed)
        self.fitted = True

    def validate_params(self) -> None:
        if float(self.params["clip_limit"]) <= 0:
            raise ValueError(f"{self.name}: clip_limit must be > 0, got {self.params['clip_limit']}")
        tiles = self.params["tile_grid_size"]
        if len(tiles) != 2 or min(int(t) for t in tiles) < 1:
            raise ValueError(f"{self.name}: tile_grid_size must be two positive ints, got {tiles}")

    def _apply(self, img: np.ndarray) -> np.ndarray:
        return apply_clahe(img, self.params["clip_limit"], self.params["tile_grid_size"])

    def fit(
        self,
        night: Images,
        day: Images | None = None,
        checkpoint_dir: str | Path | None = None,
        progress: bool = False,
    ) -> pd.DataFrame:
        """Nothing to learn; with pairs, one row of the mean absolute error before and after."""
        if day is None:
            return pd.DataFrame([{"epoch": 0}])
        night_l, day_l = as_image_list(night, "night"), as_image_list(day, "day")
        if len(night_l) != len(day_l) or any(
            a.shape != b.shape for a, b in zip(night_l, day_l, strict=False)
        ):
            return pd.DataFrame([{"epoch": 0}])
        before = np.mean([np.abs(a.astype(np.int16) - b).mean() for a, b in zip(night_l, day_l, strict=True)])
        after = np.mean(
            [np.abs(self._apply(a).astype(np.int16) - b).mean() for a, b in zip(night_l, day_l, strict=True)]
        )
        return pd.DataFrame(
            [{"epoch": 0, "train_mae_before": float(before), "train_mae_after": float(after)}]
        )

    def convert(self, images: Images, seed: int | None = None) -> Images:
        items = as_image_list(images, "images")
        return like_input([self._apply(img) for img in items], images)
