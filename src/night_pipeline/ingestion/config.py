"""The ingestion's parameters, validated once where the nodes read them, and the check of
``cameras.json`` against the frames ingestion accepted."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import pandas as pd

from night_pipeline import checks
from night_pipeline.ingestion.decode import DEFAULT_MAX_PIXELS, DEFAULT_MIN_SIDE, MIN_SIDE_FLOOR

FORMATS = ("raw_layout", "cambridge")
SIZE_KEYS = ("width", "height")


@dataclass(frozen=True)
class IngestionConfig:
    """``ingestion`` block of ``parameters_ingestion.yml`` (see its comments)."""

    format: str = "raw_layout"
    raw_root: str | None = None
    cambridge_root: str | None = None
    workers: int = 1
    chunksize: int = 8
    max_bad_fraction: float = 0.2
    night_luminance_threshold: float = 0.25
    max_pixels: int = DEFAULT_MAX_PIXELS
    min_side: int = DEFAULT_MIN_SIDE
    allow_outside_root: bool = False

    def __post_init__(self):
        checks.one_of("ingestion.format", self.format, FORMATS)
        object.__setattr__(self, "workers", checks.workers("ingestion.workers", self.workers))
        object.__setattr__(self, "chunksize", checks.integer("ingestion.chunksize", self.chunksize, 1))
        checks.number("ingestion.max_bad_fraction", self.max_bad_fraction, low=0, high=1)
        checks.number(
            "ingestion.night_luminance_threshold",
            self.night_luminance_threshold,
            low=0,
            high=1,
            open_ends="both",
        )
        object.__setattr__(self, "max_pixels", checks.integer("ingestion.max_pixels", self.max_pixels, 1))
        min_side = checks.integer("ingestion.min_side", self.min_side, 1)
        if min_side < MIN_SIDE_FLOOR:
            raise checks.ParameterError(
                f"parameter ingestion.min_side must be an integer >= {MIN_SIDE_FLOOR}, got {min_side}: "
                f"pairing's ORB keeps an 8-pixel border on each side of a frame (a side under "
                f"{MIN_SIDE_FLOOR} px leaves nothing to detect in) and a 1-pixel frame fails inside "
                "OpenCV's resize, so frames that small must be quarantined at ingestion"
            )
        object.__setattr__(self, "min_side", min_side)
        checks.one_of("ingestion.allow_outside_root", self.allow_outside_root, (True, False))
        key = "cambridge_root" if self.format == "cambridge" else "raw_root"
        if not getattr(self, key):
            raise checks.ParameterError(
                f"parameter ingestion.{key} is not set (ingestion.format={self.format})"
            )

    @property
    def root(self) -> Path:
        return Path(self.cambridge_root if self.format == "cambridge" else self.raw_root)

    @classmethod
    def from_params(cls, params: dict) -> IngestionConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(params) - known)
        if unknown:
            raise checks.ParameterError(
                f"parameter(s) {['ingestion.' + k for k in unknown]} unknown; known: {sorted(known)}"
            )
        return cls(**params)


def check_cameras(cameras, frames: pd.DataFrame, source: str) -> None:
    """Raise ``ValueError`` naming ``source`` (``cameras.json``) when it is not a mapping of
    camera name to a COLMAP camera (``model``, ``width``, ``height`` and the model's parameters:
    PINHOLE ``fx fy cx cy``, SIMPLE_RADIAL ``f cx cy k``, ...), lacks a camera a frame names, or
    gives a size other than the frames' own. Sizes, focal lengths and principal points must be
    positive, distortion coefficients finite."""
    from night_pipeline.formats.colmap_model import parameter_names

    if not isinstance(cameras, dict):
        raise ValueError(
            f"{source}: expected {{camera: {{model, width, height, fx, fy, cx, cy}}}}, "
            f"got a {type(cameras).__name__}"
        )
    for cam, group in frames.groupby("camera", sort=True):
        entry = cameras.get(cam)
        if not isinstance(entry, dict):
            raise ValueError(
                f"{source}: no camera {cam!r}, which {len(group)} frame(s) name "
                f"(e.g. {group['path'].iloc[0]}); cameras given: {sorted(cameras)}"
            )
        try:
            names = parameter_names(entry.get("model", "PINHOLE"))
        except ValueError as exc:
            raise ValueError(f"{source}: camera {cam!r}: {exc}") from None
        for key in (*SIZE_KEYS, *names):
            value = entry.get(key)
            number = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
            # sizes, focal lengths (f, fx, fy) and principal points (cx, cy) are positive
            if key in SIZE_KEYS or key[0] in "fc":
                if not (number and value > 0):
                    raise ValueError(f"{source}: camera {cam!r} {key} must be a positive number, got {value!r}")  # noqa: E501
            elif not number:
                raise ValueError(f"{source}: camera {cam!r} {key} must be a finite number, got {value!r}")
        sizes = sorted({(int(w), int(h)) for w, h in zip(group["width"], group["height"], strict=True)})
        declared = (int(entry["width"]), int(entry["height"]))
        if sizes != [declared]:
            found = ", ".join(f"{w}x{h}" for w, h in sizes)
            raise ValueError(
                f"{source}: camera {cam!r} is {declared[0]}x{declared[1]}, its frames are {found}"
            )
