"""Which frames and inputs the map localizes: named errors on bad configuration."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from night_pipeline.mapping.queries import (
    NotConverted,
    gps_metres,
    query_inputs,
    select_query_frames,
    split_converted_keys,
)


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


def test_query_frames_are_every_test_frame_whatever_was_converted():
    frames = select_query_frames(_index(), _split(), day_traversals=["day_2"])
    assert frames["frame_id"].tolist() == ["d0", "n0", "n1", "n2"]  # d1 is a training frame
    assert frames["place_id"].tolist() == ["a", "b", "b", "c"]
    assert select_query_frames(_index(), _split(), day_traversals=[], stride=2)["frame_id"].tolist() == [
        "n0",
        "n2",
    ]
    with pytest.raises(ValueError, match=r"day_traversals names \['day_9'\]"):
        select_query_frames(_index(), _split(), day_traversals=["day_9"])
    with pytest.raises(ValueError, match=r"stride must be >= 1, got 0"):
        select_query_frames(_index(), _split(), day_traversals=[], stride=0)


def test_an_input_without_an_image_of_a_frame_is_a_query_that_says_why():
    frames = select_query_frames(_index(), _split(), day_traversals=["day_2"])
    inputs = query_inputs(
        frames,
        features="sift",
        methods={"clahe": {"n0", "n1", "n2"}, "todaygan": {"n1"}, "patch_pix2pix": {"n0", "n1"}},
        baselines={"sift_dark": "sift_dark"},
        composites={"clahe + signs": {"frame": "clahe", "patches": "patch_pix2pix"}},
    )
    by_frame = {}
    for fid, name, source, conf in inputs:
        kind = source if isinstance(source, str) else "composite"
        kind = source.why if isinstance(source, NotConverted) else kind
        by_frame.setdefault(fid, []).append((name, kind, conf))
    assert by_frame["d0"] == [("day as is", "raw", "sift")]
    assert by_frame["n1"] == [
        ("night as is", "raw", "sift"),
        ("night as is, sift_dark", "raw", "sift_dark"),
        ("night → clahe", "clahe", "sift"),
        ("night → todaygan", "todaygan", "sift"),
        ("night → patch_pix2pix", "patch_pix2pix", "sift"),
        ("clahe + signs", "composite", "sift"),
    ]
    # n2: pairing verified no day frame for it, so the patch method cut and converted nothing there
    assert by_frame["n2"][3:] == [
        ("night → todaygan", "todaygan converted no frame n2", "sift"),
        ("night → patch_pix2pix", "patch_pix2pix converted no frame n2", "sift"),
        ("clahe + signs", "patch_pix2pix converted no frame n2", "sift"),
    ]
    assert len({len(v) for k, v in by_frame.items() if k != "d0"}) == 1, "every input on every night frame"
    # the patch method fitted nothing (conf/base_hard: no training patch): the composite is not
    # the CLAHE frame with nothing pasted, it is a failure of that input on every frame
    unfitted = query_inputs(
        frames,
        features="sift",
        methods={"clahe": {"n0", "n1", "n2"}},
        baselines={},
        composites={"clahe + signs": {"frame": "clahe", "patches": "patch_pix2pix"}},
    )
    composite = [s for _, name, s, _ in unfitted if name == "clahe + signs"]
    assert [s.why for s in composite] == ["patch_pix2pix converted no frame (not fitted)"] * 3


def test_gps_fixes_become_metres_at_the_origin_and_a_frame_without_one_gets_none():
    from night_pipeline.geometry import enu_to_geodetic

    lat, lon = enu_to_geodetic(np.array([0.0, 30.0, 5.0]), np.array([0.0, -4.0, 1.0]), 48.0, 11.0)[:2]
    rows = pd.DataFrame({"latitude": lat, "longitude": lon, "gps_valid": [True, True, False]})
    xy = gps_metres(rows, (48.0, 11.0))
    assert xy[:2] == pytest.approx(np.array([[0.0, 0.0], [30.0, -4.0]]), abs=0.01)
    assert np.isnan(xy[2]).all()
    assert np.isnan(gps_metres(rows, None)).all()


def test_map_frames_fixes_are_metres_at_the_maps_origin_and_a_drive_without_gps_gives_none(caplog):
    from types import SimpleNamespace

    from night_pipeline.geometry import enu_to_geodetic
    from night_pipeline.mapping.queries import map_gps_positions

    lat, lon = enu_to_geodetic(np.array([-10.0, 10.0, 0.0, 50.0]), np.zeros(4), 48.0, 11.0)[:2]
    index = pd.DataFrame(
        {"frame_id": ["m0", "m1", "m2", "q"], "latitude": lat, "longitude": lon, "gps_valid": [1, 1, 0, 1]}
    )
    maps = {
        "sift": SimpleNamespace(frames=pd.DataFrame({"frame_id": ["m1", "m0", "m2"]})),
        "orb": SimpleNamespace(frames=pd.DataFrame({"frame_id": ["m0"]})),
    }
    xy = map_gps_positions(index.astype({"gps_valid": bool}), maps)
    # the origin is the mean valid fix of the maps' frames (m0, m1): x = 0 there, rows in map order
    assert xy["sift"][:2] == pytest.approx(np.array([[10.0, 0.0], [-10.0, 0.0]]), abs=0.01)
    assert np.isnan(xy["sift"][2]).all() and xy["orb"] == pytest.approx(np.array([[-10.0, 0.0]]), abs=0.01)
    assert map_gps_positions(index, maps, retrievals=["global", "oracle"]) is None
    with caplog.at_level("WARNING"):
        assert map_gps_positions(index[["frame_id"]], maps) is None
    assert "every query fails it (no_gps_fix)" in caplog.text
