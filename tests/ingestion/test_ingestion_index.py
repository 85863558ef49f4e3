"""Per-traversal checks, conditions, the frame index and the bad-fraction guard."""

import numpy as np
import pandas as pd
import pytest

from night_pipeline.ingestion import decode
from night_pipeline.ingestion.index import (
    FRAME_INDEX_COLUMNS,
    TooManyBadFrames,
    assign_conditions,
    check_bad_fraction,
    finalise_index,
    reject_size_mismatch,
)
from night_pipeline.ingestion.sources import LISTING_COLUMNS


def _frames(rows):
    base = dict.fromkeys(LISTING_COLUMNS, np.nan)
    out = []
    for i, r in enumerate(rows):
        out.append(
            {
                **base,
                "frame_id": f"f{i}",
                "camera": "cam0",
                "path": f"p{i}.png",
                "timestamp": None,
                "channels": 1,
                "bit_depth": 8,
                "sharpness": 0.1,
                "content_hash": "h",
                **r,
            }
        )
    return pd.DataFrame(out)


def test_size_must_agree_within_camera_and_traversal_but_traversals_may_differ():
    frames = _frames(
        [{"traversal": "a", "width": 16, "height": 12}] * 3
        + [{"traversal": "a", "width": 8, "height": 12}]
        + [{"traversal": "b", "width": 8, "height": 12}] * 2
    )
    kept, rejected = reject_size_mismatch(frames)
    assert len(kept) == 5
    assert [r["reason"] for r in rejected] == [decode.SIZE_MISMATCH]
    assert rejected[0]["frame_id"] == "f3"


def test_condition_from_luminance_only_where_missing():
    frames = _frames(
        [{"traversal": "a", "condition": None, "mean_luminance": 0.1}] * 2
        + [{"traversal": "b", "condition": "night", "mean_luminance": 0.9}]
    )
    out, decisions = assign_conditions(frames, 0.25)
    assert out["condition"].tolist() == ["night", "night", "night"]
    assert out["condition_source"].tolist() == ["luminance", "luminance", "given"]
    assert decisions["a"]["source"] == "luminance" and decisions["a"]["threshold"] == 0.25


def test_index_has_contract_columns_gps_validity_and_seq_by_time():
    frames = _frames(
        [
            {
                "traversal": "a",
                "condition": "day",
                "timestamp": "2020-01-01T00:00:02",
                "latitude": 44.0,
                "longitude": -96.0,
            },
            {
                "traversal": "a",
                "condition": "day",
                "timestamp": "2020-01-01T00:00:01",
                "latitude": np.nan,
                "longitude": -96.0,
            },
        ]
    )
    frames["width"], frames["height"], frames["mean_luminance"] = 16, 12, 0.5
    frames["condition_source"] = "given"
    index = finalise_index(frames)
    assert list(index.columns) == FRAME_INDEX_COLUMNS
    assert index["frame_id"].tolist() == ["f1", "f0"]
    assert index["seq"].tolist() == [0, 1]
    assert index["gps_valid"].tolist() == [False, True]


def _rejects(n, reason="truncated"):
    return [{"path": f"t/f{i}.png", "reason": reason, "detail": "d"} for i in range(n)]


def test_bad_fraction_guard_carries_the_reasons():
    check_bad_fraction(10, _rejects(2), 0.2)
    expected = r"(?s)max_bad_fraction=0.2.*truncated: 3.*t/f0.png: truncated"
    with pytest.raises(TooManyBadFrames, match=expected):
        check_bad_fraction(10, _rejects(3), 0.2)


def test_no_frame_left_fails_whatever_the_fraction_allows():
    with pytest.raises(TooManyBadFrames, match="all 4 listed frames under /raw were quarantined"):
        check_bad_fraction(4, _rejects(4), 1.0, root="/raw")
    with pytest.raises(TooManyBadFrames, match="no frame to ingest"):
        check_bad_fraction(0, [], 1.0)


def test_mixed_formats_keep_the_most_common_and_ties_keep_the_first_frames():
    from night_pipeline.ingestion.index import reject_mixed_formats

    frames = _frames(
        [
            {"traversal": "a", "channels": c, "bit_depth": b}
            for c, b in [(1, 16), (3, 8), (3, 8), (1, 16), (4, 8)]
        ]
    )
    kept, rejected = reject_mixed_formats(frames)
    assert kept["frame_id"].tolist() == ["f0", "f3"]  # two of each: the first frame's format wins
    assert [(r["frame_id"], r["reason"]) for r in rejected] == [
        ("f1", "mixed_format"),
        ("f2", "mixed_format"),
        ("f4", "mixed_format"),
    ]
    assert rejected[2]["detail"].startswith("RGBA 8-bit where 2 of the 5 frames are gray 16-bit")
    kept, rejected = reject_mixed_formats(frames.iloc[1:].reset_index(drop=True))
    assert kept["frame_id"].tolist() == ["f1", "f2"] and len(rejected) == 2
    assert reject_mixed_formats(frames.iloc[:0])[1] == []
