"""Frames and their instance targets as torch tensors for Mask R-CNN."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from night_pipeline.annotation.masks import decode_rle
from night_pipeline.frames import read_frame
from night_pipeline.segmentation.records import FrameRecord


def image_tensor(path: str | Path) -> torch.Tensor:
    """A frame as a ``(3, H, W)`` float tensor."""
    return torch.from_numpy(np.ascontiguousarray(read_frame(path, "rgb01").transpose(2, 0, 1)))


def target_tensors(record: FrameRecord, height: int, width: int) -> dict[str, torch.Tensor]:
    """Boxes (xyxy), labels and binary masks of a record; empty masks are dropped."""
    masks, labels = [], []
    for label, rle in zip(record.labels, record.rles, strict=True):
        mask = decode_rle(rle)
        if mask.shape != (height, width):
            raise ValueError(
                f"segmentation: mask of frame {record.frame_id!r} is {mask.shape}, image is {(height, width)}"
            )
        if mask.any():
            masks.append(mask)
            labels.append(label)
    if not masks:
        return {
            "boxes": torch.zeros((0, 4)),
            "labels": torch.zeros((0,), dtype=torch.int64),
            "masks": torch.zeros((0, height, width), dtype=torch.uint8),
        }
    stack = np.stack(masks)
    boxes = []
    for mask in stack:
        ys, xs = np.nonzero(mask)
        boxes.append([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1])
    return {
        "boxes": torch.tensor(np.array(boxes), dtype=torch.float32),
        "labels": torch.tensor(labels, dtype=torch.int64),
        "masks": torch.from_numpy(stack),
    }


@dataclass(frozen=True)
class Sampling:
    """How training frames become inputs. ``scale`` resizes frames (and masks) first, the way the
    model's transform would at inference; ``crop`` (``[h, w]``) then cuts a window at full detail,
    centred on a random instance with probability ``object_bias`` (small objects are rare pixels),
    else anywhere; instances left with fewer than ``min_mask_px`` pixels are dropped. ``hflip`` is
    the flip probability."""

    hflip: float = 0.0
    crop: tuple[int, int] | list[int] | None = None
    scale: float = 1.0
    object_bias: float = 0.75
    min_mask_px: int = 4


class FrameDataset(Dataset):
    """Map-style dataset of ``(image, target)`` for training (``sampling``), seeded per
    ``(seed, epoch, index)``. With crops the model must not resize again in training:
    ``train_detector`` sets ``transform._skip_resize``."""

    def __init__(
        self,
        records: list[FrameRecord],
        sampling: Sampling = Sampling(),  # noqa: B008  (frozen: a shared default is safe)
        seed: int = 0,
    ):
        hflip, crop, scale = sampling.hflip, sampling.crop, sampling.scale
        object_bias, min_mask_px = sampling.object_bias, sampling.min_mask_px
        self.records = records
        self.hflip = float(hflip)
        self.seed = int(seed)
        self.crop = tuple(int(v) for v in crop) if crop else None
        self.scale = float(scale)
        self.object_bias = float(object_bias)
        self.min_mask_px = int(min_mask_px)
        self.epoch = 0

    def __len__(self) -> int:
        return len(self.records)

    def _resize(self, image: torch.Tensor, target: dict) -> tuple[torch.Tensor, dict]:
        if abs(self.scale - 1.0) < 1e-6:
            return image, target
        size = (round(image.shape[1] * self.scale), round(image.shape[2] * self.scale))
        image = torch.nn.functional.interpolate(image[None], size=size, mode="bilinear", align_corners=False)[
            0
        ]
        if len(target["masks"]):
            target["masks"] = torch.nn.functional.interpolate(
                target["masks"][None].float(), size=size, mode="nearest"
            )[0].to(torch.uint8)
        return image, _refit(target, self.min_mask_px)

    def _crop(self, image: torch.Tensor, target: dict, rng: np.random.Generator):
        ch, cw = min(self.crop[0], image.shape[1]), min(self.crop[1], image.shape[2])
        h, w = image.shape[1:]
        if len(target["boxes"]) and rng.random() < self.object_bias:
            box = target["boxes"][int(rng.integers(len(target["boxes"])))].tolist()
            cy, cx = (box[1] + box[3]) / 2, (box[0] + box[2]) / 2
            y0 = int(np.clip(cy - ch / 2 + rng.uniform(-ch / 4, ch / 4), 0, h - ch))
            x0 = int(np.clip(cx - cw / 2 + rng.uniform(-cw / 4, cw / 4), 0, w - cw))
        else:
            y0, x0 = int(rng.integers(h - ch + 1)), int(rng.integers(w - cw + 1))
        image = image[:, y0 : y0 + ch, x0 : x0 + cw]
        target["masks"] = target["masks"][:, y0 : y0 + ch, x0 : x0 + cw]
        return image, _refit(target, self.min_mask_px)

    def __getitem__(self, index: int):
        record = self.records[index]
        image = image_tensor(record.path)
        target = target_tensors(record, image.shape[1], image.shape[2])
        rng = np.random.default_rng([self.seed, self.epoch, index])
        image, target = self._resize(image, target)
        if self.crop:
            image, target = self._crop(image, target, rng)
        if self.hflip > 0 and rng.random() < self.hflip:
            width = image.shape[2]
            image = image.flip(-1)
            target["masks"] = target["masks"].flip(-1)
            boxes = target["boxes"].clone()
            boxes[:, 0], boxes[:, 2] = width - target["boxes"][:, 2], width - target["boxes"][:, 0]
            target["boxes"] = boxes
        return image, target


def _refit(target: dict, min_px: int) -> dict:
    """Recompute boxes from masks, dropping instances with fewer than ``min_px`` pixels."""
    masks = target["masks"]
    keep = masks.flatten(1).sum(1) >= max(min_px, 1) if len(masks) else torch.zeros(0, dtype=torch.bool)
    masks, labels = masks[keep], target["labels"][keep]
    boxes = torch.zeros((len(masks), 4))
    for i, mask in enumerate(masks):
        ys, xs = torch.nonzero(mask, as_tuple=True)
        boxes[i] = torch.tensor([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], dtype=torch.float32)
    return {"boxes": boxes, "labels": labels, "masks": masks}


def collate(batch):
    """Lists of images and targets, as torchvision detection models take them."""
    return [b[0] for b in batch], [b[1] for b in batch]
