"""Frames, masks and poses as the pose regressor sees them.

Each frame is resized so its height is ``resize_height`` (aspect kept), then cropped to
``crop`` x ``crop``: a random crop for training (seeded by ``seed``, the epoch and the frame, so a
resumed run sees the same crops), the central crop for testing. Every channel is standardised
with the dataset's mean and standard deviation, and for masked (MT) inputs the pixels of dynamic
objects are then set to zero with :func:`night_pipeline.masking.masks.masked_standardise`.
The masked fraction is measured on the crop the network sees, whether or not it is masked.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import torch

from night_pipeline.frames import read_frame
from night_pipeline.localization.errors import pose_targets
from night_pipeline.masking.masks import masked_standardise


def _value(item):
    return item() if callable(item) else item


def match_channels(image: np.ndarray, channels: int) -> np.ndarray:
    """``image`` with ``channels`` channels (gray <-> BGR), ``(H, W)`` for one channel."""
    img = np.asarray(image)
    have = 1 if img.ndim == 2 else img.shape[2]
    if have == channels:
        return img[..., 0] if img.ndim == 3 and channels == 1 else img
    if channels == 1:
        return cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2GRAY) if have >= 3 else img[..., 0]
    if have == 1:
        gray = img if img.ndim == 2 else img[..., 0]
        return np.repeat(gray[..., None], channels, axis=2)
    raise ValueError(f"cannot turn a {have}-channel image into {channels} channels")


def resize_to_height(image: np.ndarray, height: int, nearest: bool = False) -> np.ndarray:
    h, w = image.shape[:2]
    width = max(1, round(w * height / h))
    if (h, w) == (height, width):
        return image
    interp = cv2.INTER_NEAREST if nearest else cv2.INTER_AREA
    return cv2.resize(image, (width, height), interpolation=interp)


def crop_origin(shape: tuple[int, int], crop: int, rng: np.random.Generator | None) -> tuple[int, int]:
    """Top-left corner of a ``crop`` window: random with ``rng``, central without."""
    h, w = shape
    if crop > h or crop > w:
        raise ValueError(
            f"localization: crop {crop} px is larger than the resized frame ({w}x{h}); "
            "raise resize_height or lower crop"
        )
    if rng is None:
        return (h - crop) // 2, (w - crop) // 2
    return int(rng.integers(0, h - crop + 1)), int(rng.integers(0, w - crop + 1))


@dataclass(frozen=True)
class FrameSource:
    """Where frames come from: files under ``root`` (the ``path`` column is relative to it), or
    ``images`` (``frame_id -> image``, array or loader; e.g. converted frames) in their place;
    ``masks``: ``frame_id -> mask`` (array or loader, nonzero = dynamic), needed for masked inputs
    and for the masked fraction (NaN without)."""

    root: str | Path | None = None
    images: Mapping[str, Callable | np.ndarray] | None = None
    masks: Mapping[str, Callable | np.ndarray] | None = None


@dataclass(frozen=True)
class FrameInputs:
    """How frames become network inputs: per-channel ``mean``/``std`` (pixel units), the resize
    to ``resize_height`` and the square ``crop`` (random in training, central otherwise);
    ``masked``: dynamic pixels standardised to zero (MT); ``cache``: resized frames and masks kept
    in memory."""

    mean: Sequence[float] = (0.0,)
    std: Sequence[float] = (1.0,)
    resize_height: int = 1
    crop: int = 1
    masked: bool = False
    cache: bool = True


class PoseFrameDataset(torch.utils.data.Dataset):
    """Frames of ``records`` (columns ``frame_id``, ``path`` and the pose) from ``source`` as
    network inputs (``inputs``); training crops are random, seeded by ``(seed, epoch, frame)``."""

    def __init__(
        self,
        records: pd.DataFrame,
        source: FrameSource,
        inputs: FrameInputs = FrameInputs(),  # noqa: B008  (frozen: a shared default is safe)
        train: bool = False,
        seed: int = 0,
    ):
        root, masks, images = source.root, source.masks, source.images
        mean, std, masked = inputs.mean, inputs.std, inputs.masked
        self.records = records.reset_index(drop=True)
        self.frame_ids = self.records["frame_id"].astype(str).tolist()
        self.poses = pose_targets(self.records)
        self.root = None if root is None else Path(root)
        self.mean = np.asarray(mean, np.float32).ravel()
        self.std = np.asarray(std, np.float32).ravel()
        self.channels = len(self.mean)
        self.resize_height, self.crop = int(inputs.resize_height), int(inputs.crop)
        self.train, self.masked = bool(train), bool(masked)
        self.masks, self.images = masks, images
        self.seed, self.epoch = int(seed), 0
        self._cache: dict[int, tuple[np.ndarray, np.ndarray | None]] | None = {} if inputs.cache else None
        if masked and masks is None:
            raise ValueError("localization: masked inputs (MT) need the dynamic masks")
        if masks is not None:
            absent = [f for f in self.frame_ids if f not in masks]
            if absent:
                raise ValueError(
                    f"localization: {len(absent)} frame(s) have no dynamic mask, e.g. {absent[:5]}"
                )
        if images is not None:
            absent = [f for f in self.frame_ids if f not in images]
            if absent:
                raise ValueError(f"localization: {len(absent)} frame(s) have no image, e.g. {absent[:5]}")

    def __len__(self) -> int:
        return len(self.frame_ids)

    def read(self, i: int) -> np.ndarray:
        fid = self.frame_ids[i]
        if self.images is not None:
            image = _value(self.images[fid])
        else:
            if self.root is None:
                raise ValueError("localization: no image root and no image mapping")
            image = read_frame(self.root / self.records.at[i, "path"])
        return match_channels(image, self.channels)

    def load_resized(self, i: int) -> tuple[np.ndarray, np.ndarray | None]:
        """The resized frame and its resized boolean mask (``None`` without masks)."""
        if self._cache is not None and i in self._cache:
            return self._cache[i]
        image = self.read(i)
        h, w = image.shape[:2]
        mask = None
        if self.masks is not None:
            m = np.asarray(_value(self.masks[self.frame_ids[i]]))
            if m.ndim == 3:
                m = m[..., 0]
            if m.shape != (h, w):
                raise ValueError(
                    f"localization: mask of {self.frame_ids[i]} is {m.shape[::-1]}, frame is {(w, h)}"
                )
            mask = resize_to_height((m > 0).astype(np.uint8), self.resize_height, nearest=True).astype(bool)
        out = (resize_to_height(image, self.resize_height), mask)
        if self._cache is not None:
            self._cache[i] = out
        return out

    def __getitem__(self, i: int) -> dict:
        image, mask = self.load_resized(i)
        rng = np.random.default_rng([self.seed, self.epoch, i]) if self.train else None
        top, left = crop_origin(image.shape[:2], self.crop, rng)
        window = (slice(top, top + self.crop), slice(left, left + self.crop))
        img = image[window]
        m = None if mask is None else mask[window]
        x = masked_standardise(img, m if self.masked else None, self.mean, self.std)
        return {
            "image": torch.from_numpy(np.ascontiguousarray(x.transpose(2, 0, 1))),
            "pose": torch.from_numpy(self.poses[i].astype(np.float32)),
            "masked_fraction": float(m.mean()) if m is not None else float("nan"),
            "index": i,
        }

    def black_value(self) -> np.ndarray:
        """The standardised value of a black (0) pixel, per channel: the saliency baseline."""
        return (0.0 - self.mean) / self.std


def collate(items: list[dict]) -> dict:
    return {
        "image": torch.stack([it["image"] for it in items]),
        "pose": torch.stack([it["pose"] for it in items]),
        "masked_fraction": torch.tensor([it["masked_fraction"] for it in items], dtype=torch.float64),
        "index": torch.tensor([it["index"] for it in items]),
    }
