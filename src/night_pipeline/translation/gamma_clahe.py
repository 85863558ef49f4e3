"""Gamma correction followed by CLAHE: ``255 * (x / 255) ** gamma`` (gamma < 1 brightens the dark night
levels), then :func:`~night_pipeline.translation.clahe.apply_clahe`."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from night_pipeline.translation.clahe import Clahe, apply_clahe


def gamma_lut(gamma: float) -> np.ndarray:
    """256-entry uint8 LUT of ``255 * (x / 255) ** gamma`` rounded."""
    levels = np.arange(256, dtype=np.float64) / 255.0
    return np.clip(np.rint(255.0 * levels**gamma), 0, 255).astype(np.uint8)


class GammaClahe(Clahe):
    name: ClassVar[str] = "gamma_clahe"
    DEFAULTS: ClassVar[dict[str, Any]] = {"gamma": 0.5, "clip_limit": 2.0, "tile_grid_size": [8, 8]}

    def validate_params(self) -> None:
        if float(self.params["gamma"]) <= 0:
            raise ValueError(f"{self.name}: gamma must be > 0, got {self.params['gamma']}")
        super().validate_params()

    def _apply(self, img: np.ndarray) -> np.ndarray:
        lut = gamma_lut(float(self.params["gamma"]))
        return apply_clahe(lut[img], self.params["clip_limit"], self.params["tile_grid_size"])
