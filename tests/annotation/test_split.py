"""Split by place: no place on two sides, stratified by condition, from poses, GPS or blocks."""

import numpy as np
import pandas as pd
import pytest

from night_pipeline.annotation.split import split_by_place
from night_pipeline.geometry import enu_to_geodetic


def _drive(n_per=120, step_m=1.0, with_pose=True, with_gps=True):
    rows = []
    for t, cond, offset in (("day_1", "day", 0.0), ("day_2", "day", 0.4), ("night_1", "night", 0.7)):
        for i in range(n_per):
            s = offset + i * step_m
            x, y = s * np.cos(0.3), s * np.sin(0.3) + 0.02 * s**1.2
            lat, lon = enu_to_geodetic(np.array([x]), np.array([y]), 44.3, -96.8)[:2]
            rows.append(
                {
                    "frame_id": f"{t}_{i:05d}",
                    "traversal": t,
                    "camera": "cam0",
                    "condition": cond,
                    "seq": i,
                    "x": x if with_pose else np.nan,
                    "y": y if with_pose else np.nan,
                    "latitude": float(lat[0]) if with_gps else np.nan,
                    "longitude": float(lon[0]) if with_gps else np.nan,
                    "gps_valid": with_gps,
                }
            )
    return pd.DataFrame(rows)


FRACTIONS = {"train": 0.6, "val": 0.2, "test": 0.2}


@pytest.mark.parametrize(
    ("kwargs", "method"),
    [({}, "pose"), ({"with_pose": False}, "gps"), ({"with_pose": False, "with_gps": False}, "blocks")],
)
def test_no_place_on_two_sides(kwargs, method):
    frames = _drive(**kwargs)
    split, summary = split_by_place(frames, FRACTIONS, place_length_m=10.0, block_frames=10, seed=3)
    assert summary["method"] == method
    assert len(split) == len(frames) and split["frame_id"].is_unique
    assert (split.groupby("place_id")["split"].nunique() == 1).all()
    assert set(split["split"]) == {"train", "val", "test"}


def test_same_place_across_traversals_shares_split_and_is_stratified():
    frames = _drive()
    split, summary = split_by_place(frames, FRACTIONS, place_length_m=10.0, seed=0)
    merged = frames.merge(split, on="frame_id")
    # frame i of every traversal is within 1 m of the others: same place, same split
    by_index = merged.assign(i=merged["seq"]).groupby("i")["split"].nunique()
    assert (by_index > 1).sum() < summary["places"]  # only at place borders (1 m apart)
    for cond in ("day", "night"):
        share = merged[merged["condition"] == cond]["split"].value_counts(normalize=True)
        assert abs(share["train"] - 0.6) < 0.15 and share["test"] > 0.05
    # adjacent frames of a traversal are in one split except where a place ends
    night = merged[merged["traversal"] == "night_1"].sort_values("seq")
    changes = (night["split"] != night["split"].shift()).sum() - 1
    assert changes <= summary["places"]


def test_deterministic_and_seed_matters():
    frames = _drive()
    a, _ = split_by_place(frames, FRACTIONS, place_length_m=10.0, seed=1)
    b, _ = split_by_place(frames, FRACTIONS, place_length_m=10.0, seed=1)
    c, _ = split_by_place(frames, FRACTIONS, place_length_m=10.0, seed=2)
    assert a.equals(b)
    assert not a["split"].equals(c["split"])


def test_bad_fractions_and_forced_method():
    frames = _drive(with_pose=False)
    with pytest.raises(ValueError, match="fractions"):
        split_by_place(frames, {"train": -1.0})
    with pytest.raises(ValueError, match="method 'pose' but frame_index has missing x/y"):
        split_by_place(frames, FRACTIONS, method="pose")


def test_without_poses_a_traversal_too_short_for_every_split_is_cut_finer():
    """Three night and five day frames (a real sample): blocks of 25 would put each traversal in
    one split; blocks of one frame give the test split frames of both conditions."""
    frames = pd.DataFrame(
        {
            "frame_id": [f"d{i}" for i in range(5)] + [f"n{i}" for i in range(3)],
            "traversal": ["day"] * 5 + ["night"] * 3,
            "camera": "cam0",
            "condition": ["day"] * 5 + ["night"] * 3,
        }
    )
    split, summary = split_by_place(frames, {"train": 0.62, "val": 0.05, "test": 0.33}, block_frames=25)
    assert summary["method"] == "blocks" and summary["places"] == 8
    test = set(split.loc[split["split"] == "test", "frame_id"])
    assert any(f.startswith("n") for f in test) and any(f.startswith("d") for f in test)
    long = pd.concat([frames.assign(frame_id=frames["frame_id"] + f"_{k}") for k in range(25)])
    assert split_by_place(long, {"train": 0.62, "val": 0.05, "test": 0.33}, block_frames=25)[1]["places"] < 40
