"""A toy trajectory for the localization tests: frames on disk whose content depends on the place."""

from __future__ import annotations

import pandas as pd
import pytest


@pytest.fixture
def toy(tmp_path, toy_frames):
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
