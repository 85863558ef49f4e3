"""Tiny frames (64x64 gray, bright squares and discs) with COCO labels, for fast CPU training tests."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from night_pipeline.annotation.masks import encode_rle
from night_pipeline.segmentation.records import FrameRecord


def make_frames(root, n: int = 6, size: int = 64, seed: int = 0) -> list[FrameRecord]:
    rng = np.random.default_rng(seed)
    records = []
    for i in range(n):
        image = (rng.random((size, size)) * 40).astype(np.uint8)
        labels, rles = [], []
        for label in (1, 2):
            mask = np.zeros((size, size), np.uint8)
            x, y = rng.integers(4, size - 20, 2)
            if label == 1:
                mask[y : y + 12, x : x + 12] = 1
            else:
                cv2.circle(mask, (int(x) + 7, int(y) + 7), 6, 1, -1)
            image[mask > 0] = 200 if label == 1 else 120
            labels.append(label)
            rles.append(encode_rle(mask))
        path = root / f"f_{i:03d}.png"
        cv2.imwrite(str(path), image)
        records.append(FrameRecord(f"f_{i:03d}", str(path), "night" if i % 2 else "day", labels, rles))
    return records


TINY_MODEL = dict(
    backbone="resnet18",
    norm="group",
    fpn_channels=16,
    representation_size=32,
    mask_head_layers=1,
    mask_head_channels=16,
    min_size=64,
    max_size=64,
    anchor_sizes=[8, 16, 32, 64, 128],
    rpn_post_nms_top_n_train=64,
    box_batch_size_per_image=32,
    rpn_pre_nms_top_n_test=50,
    rpn_post_nms_top_n_test=20,
    box_detections_per_img=10,
)


@pytest.fixture
def tiny_frames(tmp_path):
    return make_frames(tmp_path)


@pytest.fixture
def tiny_model() -> dict:
    return dict(TINY_MODEL)
