"""A toy trajectory for the localization tests: frames on disk whose content depends on the place."""

from __future__ import annotations

import cv2
import numpy as np
import pandas as pd
import pytest

from night_pipeline.geometry import camera_rotation, rotation_to_quaternion


def toy_frames(
    root,
    traversal: str,
    n: int,
    offset: float = 0.0,
    size=(48, 40),
    night: bool = False,
    masked_every: int = 3,
) -> tuple[pd.DataFrame, dict[str, np.ndarray]]:
    """``n`` frames 1 m apart along x; each shows stripes whose phase follows the position, and
    every ``masked_every``-th frame a bright 'car' box that its dynamic mask covers."""
    w, h = size
    rows, masks = [], {}
    (root / traversal).mkdir(parents=True, exist_ok=True)
    xs = np.arange(w)[None, :]
    for i in range(n):
        pos = i + offset
        img = (127 + 100 * np.sin(xs / 5.0 + pos * 0.25) * np.ones((h, 1))).astype(np.uint8)
        mask = np.zeros((h, w), np.uint8)
        if masked_every and i % masked_every == 0:
            img[10:22, 8:24] = 250
            mask[10:22, 8:24] = 255
        if night:
            img = (img * 0.3).astype(np.uint8)
        fid = f"{traversal}_{i:03d}"
        rel = f"{traversal}/{fid}.png"
        cv2.imwrite(str(root / rel), img)
        q = rotation_to_quaternion(camera_rotation(0.02 * pos))
        rows.append(
            {
                "frame_id": fid,
                "traversal": traversal,
                "condition": "night" if night else "day",
                "camera": "cam0",
                "path": rel,
                "seq": i,
                "width": w,
                "height": h,
                "x": pos,
                "y": 0.1 * pos,
                "z": 1.4,
                "qw": q[0],
                "qx": q[1],
                "qy": q[2],
                "qz": q[3],
            }
        )
        masks[fid] = mask
    return pd.DataFrame(rows), masks


@pytest.fixture
def toy(tmp_path):
    """Train (day_1), test (day_2, night_1) frames, masks, mask_stats and channel statistics."""
    parts = [
        toy_frames(tmp_path, "day_1", 12),
        toy_frames(tmp_path, "day_2", 6, offset=0.4),
        toy_frames(tmp_path, "night_1", 6, offset=0.7, night=True),
    ]
    index = pd.concat([p[0] for p in parts], ignore_index=True)
    masks = {k: v for p in parts for k, v in p[1].items()}
    stats = pd.DataFrame(
        {"frame_id": list(masks), "masked_fraction": [float((m > 0).mean()) for m in masks.values()]}
    )
    return {
        "root": tmp_path,
        "frame_index": index,
        "masks": masks,
        "mask_stats": stats,
        "channel_statistics": {"mean": [120.0], "std": [60.0]},
    }
