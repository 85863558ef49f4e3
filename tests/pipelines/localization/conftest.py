"""A toy trajectory for the localization and night-localization node tests, and tiny params."""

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


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("toy")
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


@pytest.fixture(scope="module")
def params(toy):
    return {
        "image_root": str(toy["root"]),
        "train_traversals": ["day_1"],
        "test_traversals": ["day_2", "night_1"],
        "backbones": ["resnet18"],
        "checkpoints": {},
        "device": "cpu",
        "num_threads": 1,
        "checkpoint_dir": str(toy["root"] / "checkpoints"),
        "resume": True,
        "progress": False,
        "seed": 0,
        "model": {
            "fc_units": 16,
            "dropout": 0.12,
            "bn_momentum": 0.01,
            "init_output_to_mean_pose": True,
            "scale_output_to_training_spread": True,
        },
        "input": {"resize_height": 32, "crop": 32},
        "train": {
            "epochs": 1,
            "batch_size": 4,
            "steps_per_epoch": 1,
            "lr": 1e-4,
            "betas": [0.9, 0.999],
            "s_x": 0.6,
            "s_q": 0.2,
        },
        "eval": {"batch_size": 8},
        "baselines": {"descriptor_size": [24, 20]},
        "bootstrap": {"n_boot": 50, "confidence": 0.95},
        "thresholds": [[0.25, 2.0], [0.5, 5.0], [5.0, 10.0]],
        "saliency": {
            "frames": 1,
            "traversal": "day_2",
            "targets": ["position", "rotation"],
            "n_steps": 3,
            "nt_samples": 2,
            "noise_fraction": 0.1,
            "internal_batch_size": 8,
        },
        "night": {"day_traversal": "day_2", "night_traversal": "night_1", "methods": None},
    }
