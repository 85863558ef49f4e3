"""Which frames and inputs the map localizes: named errors on bad configuration."""

from __future__ import annotations

import pandas as pd
import pytest

from night_pipeline.mapping.queries import query_inputs, select_query_frames, split_converted_keys


def _index():
    return pd.DataFrame(
        {
            "frame_id": ["d0", "d1", "n0", "n1", "n2"],
            "traversal": ["day_2", "day_2", "night_1", "night_1", "night_1"],
            "condition": ["day", "day", "night", "night", "night"],
        }
    )


def _split():
    return pd.DataFrame(
        {
            "frame_id": ["d0", "d1", "n0", "n1", "n2"],
            "split": ["test", "train", "test", "test", "test"],
            "place_id": list("aabbc"),
        }
    )


def test_converted_keys_split_into_methods_and_a_bad_key_is_named():
    assert split_converted_keys(["clahe/n0", "clahe/n1", "todaygan/n0"]) == {
        "clahe": {"n0", "n1"},
        "todaygan": {"n0"},
    }
    with pytest.raises(ValueError, match=r"key 'clahe_n0' is not '<method>/<frame_id>'"):
        split_converted_keys(["clahe_n0"])


def test_query_frames_are_test_frames_and_night_frames_every_input_has():
    frames = select_query_frames(_index(), _split(), day_traversals=["day_2"], night_frames={"n0", "n2"})
    assert frames["frame_id"].tolist() == ["d0", "n0", "n2"]
    assert frames["place_id"].tolist() == ["a", "b", "c"]
    with pytest.raises(ValueError, match=r"day_traversals names \['day_9'\]"):
        select_query_frames(_index(), _split(), day_traversals=["day_9"], night_frames=set())
    with pytest.raises(ValueError, match=r"stride must be >= 1, got 0"):
        select_query_frames(_index(), _split(), day_traversals=[], night_frames=set(), stride=0)
    with pytest.raises(ValueError, match=r"1 frame\(s\) not in frame_index"):
        select_query_frames(_index(), _split(), day_traversals=[], night_frames={"n9"})


def test_day_frames_get_one_input_and_night_frames_every_one_that_exists():
    frames = select_query_frames(_index(), _split(), day_traversals=["day_2"], night_frames={"n0", "n1"})
    inputs = query_inputs(
        frames,
        features="sift",
        methods={"clahe": {"n0", "n1"}, "todaygan": {"n1"}},
        baselines={"sift_dark": "sift_dark"},
        composites={"clahe + signs": {"frame": "clahe", "patches": "patch_pix2pix"}},
    )
    by_frame = {}
    for fid, name, source, conf in inputs:
        by_frame.setdefault(fid, []).append((name, source if isinstance(source, str) else "composite", conf))
    assert by_frame["d0"] == [("day as is", "raw", "sift")]
    assert by_frame["n0"] == [
        ("night as is", "raw", "sift"),
        ("night as is, sift_dark", "raw", "sift_dark"),
        ("night → clahe", "clahe", "sift"),
        ("clahe + signs", "composite", "sift"),
    ]
    assert ("night → todaygan", "todaygan", "sift") in by_frame["n1"]
