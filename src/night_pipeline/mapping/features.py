"""Local features with named configurations, as hloc's ``extract_features.confs``.

``CONFS`` maps a name to an OpenCV detector and its settings; a comparison is a loop over names,
and a new detector is one more entry. ``sift_dark`` is SIFT with a quarter of the default contrast
threshold: the feature-level remedy for dark frames, which converts no pixel (pycolmap's SIFT
calls the same setting ``peak_threshold``).

Keypoints are in OpenCV pixel coordinates (the centre of the top-left pixel is (0, 0)); COLMAP's
origin is that pixel's corner, so :func:`to_colmap` adds 0.5, as hloc does on import.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from night_pipeline.atomic import write_bytes
from night_pipeline.frames import to_gray8

CONFS: dict[str, dict] = {
    "sift": {"detector": "sift", "max_keypoints": 4000, "contrast_threshold": 0.04, "edge_threshold": 10},
    "sift_dark": {
        "detector": "sift",
        "max_keypoints": 4000,
        "contrast_threshold": 0.01,
        "edge_threshold": 10,
    },
    "orb": {"detector": "orb", "max_keypoints": 4000, "fast_threshold": 10},
}

# descriptor family of each detector: features of one family can be matched with each other
DESCRIPTOR = {"sift": "float", "orb": "binary"}


@dataclass(frozen=True)
class LocalFeatures:
    """Keypoints ``(N, 2)`` float32 (OpenCV pixel coordinates) and their descriptors ``(N, D)``."""

    points: np.ndarray
    descriptors: np.ndarray

    def __len__(self) -> int:
        return len(self.points)


def resolve_conf(conf: str | dict) -> dict:
    """A configuration by name (``CONFS``) or as a dict; a dict with ``base`` overrides that entry."""
    if isinstance(conf, str):
        if conf not in CONFS:
            raise ValueError(f"mapping: unknown feature configuration {conf!r}; known: {sorted(CONFS)}")
        return dict(CONFS[conf])
    conf = dict(conf)
    base = conf.pop("base", None)
    out = resolve_conf(base) if base is not None else {}
    out.update(conf)
    if out.get("detector") not in DESCRIPTOR:
        raise ValueError(f"mapping: feature configuration {conf!r} needs detector in {sorted(DESCRIPTOR)}")
    return out


def _detector(conf: dict):
    if conf["detector"] == "sift":
        return cv2.SIFT_create(
            nfeatures=int(conf["max_keypoints"]),
            contrastThreshold=float(conf["contrast_threshold"]),
            edgeThreshold=float(conf.get("edge_threshold", 10)),
        )
    return cv2.ORB_create(nfeatures=int(conf["max_keypoints"]), fastThreshold=int(conf["fast_threshold"]))


def extract(image: np.ndarray, conf: str | dict) -> LocalFeatures:
    """Local features of one image (any depth or channel count: it is read as 8-bit gray)."""
    conf = resolve_conf(conf)
    gray = to_gray8(np.asarray(image))
    kps, desc = _detector(conf).detectAndCompute(gray, None)
    if desc is None or not kps:
        width = 128 if conf["detector"] == "sift" else 32
        dtype = np.float32 if conf["detector"] == "sift" else np.uint8
        return LocalFeatures(np.empty((0, 2), np.float32), np.empty((0, width), dtype))
    return LocalFeatures(np.array([k.pt for k in kps], np.float32), desc)


def to_colmap(points: np.ndarray) -> np.ndarray:
    """OpenCV pixel coordinates to COLMAP's (origin at the top-left pixel's corner)."""
    return np.asarray(points, np.float64) + 0.5


def save_features(path: str | os.PathLike, features: LocalFeatures) -> None:
    """Write features to an ``.npz`` under a temporary name, then rename: never half-written."""
    buf = io.BytesIO()
    np.savez(buf, points=features.points, descriptors=features.descriptors)
    write_bytes(Path(path), buf.getvalue(), fsync=False)


def load_features(path: str | os.PathLike) -> LocalFeatures:
    with np.load(path) as z:
        return LocalFeatures(z["points"], z["descriptors"])
