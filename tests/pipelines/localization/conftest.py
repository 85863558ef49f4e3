"""A toy trajectory for the localization and night-localization node tests, and tiny params."""

from __future__ import annotations

import pandas as pd
import pytest


@pytest.fixture(scope="module")
def toy(tmp_path_factory, toy_frames):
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
