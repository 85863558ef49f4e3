"""Known answers for the query plan (``mapping.queries``): which frames are queried, with which
features, GPS fix and camera, and which patches a composite pastes. Every figure of the map
localization table is computed on what these functions hand over; the maps here are stand-ins
with the attributes the plan reads (cameras, features, frames), so each answer is set by hand."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from night_pipeline.geometry import enu_to_geodetic
from night_pipeline.mapping.features import resolve_conf
from night_pipeline.mapping.queries import (
    NotConverted,
    QuerySources,
    build_queries,
    map_gps_positions,
    paste_converted_patches,
    plan_queries,
)

LAT0, LON0 = 48.0, 11.0
CAMERA = {"model": "PINHOLE", "width": 32, "height": 24, "params": [30.0, 30.0, 16.0, 12.0]}


def _fix(east, north):
    lat, lon = enu_to_geodetic(np.atleast_1d(float(east)), np.atleast_1d(float(north)), LAT0, LON0)[:2]
    return float(lat[0]), float(lon[0])


def _drive():
    """Map frames m0, m1 at east -10 and +10 (their mean fix is the origin); day_2 test frame d0;
    night frames n0 (test, at east 30, north -4), n1 (test, no fix), n2 (train)."""
    rows = []
    for fid, trav, cond, east, north, valid in [
        ("m0", "day_1", "day", -10, 0, True),
        ("m1", "day_1", "day", 10, 0, True),
        ("d0", "day_2", "day", 5, 1, True),
        ("n0", "night_1", "night", 30, -4, True),
        ("n1", "night_1", "night", 0, 0, False),
        ("n2", "night_1", "night", 7, 2, True),
    ]:
        lat, lon = _fix(east, north)
        rows.append(
            {
                "frame_id": fid,
                "traversal": trav,
                "condition": cond,
                "path": f"{trav}/{fid}.png",
                "width": 32,
                "height": 24,
                "x": float(east),
                "y": float(north),
                "z": 1.5,
                "latitude": lat if valid else np.nan,
                "longitude": lon if valid else np.nan,
                "gps_valid": valid,
            }
        )
    frame_index = pd.DataFrame(rows)
    split = pd.DataFrame(
        {
            "frame_id": frame_index["frame_id"],
            "split": ["train", "train", "test", "test", "test", "train"],
            "place_id": ["p0", "p0", "p1", "p1", "p2", "p3"],
        }
    )
    return frame_index, split


def _map(features="sift", cameras=None):
    cameras = cameras or {"cam0": CAMERA}
    return SimpleNamespace(
        cameras=cameras,
        camera=next(iter(cameras.values())) if len(cameras) == 1 else None,
        info={"features": features},
        frames=pd.DataFrame({"frame_id": ["m0", "m1"]}),
    )


def _converted(*frames, method="clahe"):
    return {f"{method}/{f}": np.zeros((24, 32), np.uint8) for f in frames}


def test_only_the_split_s_frames_are_queried_and_every_input_on_each_night_frame():
    frame_index, split = _drive()
    frames, inputs = plan_queries(
        frame_index, split, _converted("n0"), {"sift": _map()}, day_traversals=["day_2"]
    )
    assert frames["frame_id"].tolist() == ["d0", "n0", "n1"]  # n2 is a training frame
    assert [(f, name) for f, name, *_ in inputs] == [
        ("d0", "day as is"),
        ("n0", "night as is"),
        ("n0", "night → clahe"),
        ("n1", "night as is"),
        ("n1", "night → clahe"),
    ]
    assert isinstance(inputs[-1][2], NotConverted) and inputs[-1][2].why == "clahe converted no frame n1"
    everything, _ = plan_queries(frame_index, split, {}, {"sift": _map()}, day_traversals=[], split=None)
    assert everything["frame_id"].tolist() == ["n0", "n1", "n2"]


def test_each_query_s_gps_fix_is_east_and_north_metres_at_the_map_frames_mean_fix():
    frame_index, split = _drive()
    frames, _ = plan_queries(frame_index, split, {}, {"sift": _map()}, day_traversals=["day_2"])
    at = frames.set_index("frame_id")
    assert (at.loc["n0", "gps_east"], at.loc["n0", "gps_north"]) == pytest.approx((30.0, -4.0), abs=0.01)
    assert (at.loc["d0", "gps_east"], at.loc["d0", "gps_north"]) == pytest.approx((5.0, 1.0), abs=0.01)
    assert np.isnan(at.loc["n1", ["gps_east", "gps_north"]].to_numpy(float)).all()
    # ... and the query carries it (a frame without a fix carries none: GPS-prior fails it)
    queries = {
        q.frame_id: q
        for q in build_queries(
            frames,
            plan_queries(frame_index, split, {}, {"sift": _map()}, day_traversals=["day_2"])[1],
            QuerySources("root", {}),
        )
    }
    assert queries["n0"].gps == pytest.approx((30.0, -4.0), abs=0.01)
    assert queries["n1"].gps is None


def test_map_frames_fixes_keep_the_map_s_rows_when_one_has_no_row_in_the_frame_index():
    frame_index, _ = _drive()
    sfm = SimpleNamespace(frames=pd.DataFrame({"frame_id": ["m1", "gone", "m0"]}))
    xy = map_gps_positions(frame_index, {"sift": sfm})["sift"]
    # the origin is the mean fix of m0 and m1 (0, 0); "gone" has no fix, its row stays
    assert xy[0] == pytest.approx([10.0, 0.0], abs=0.01) and xy[2] == pytest.approx([-10.0, 0.0], abs=0.01)
    assert xy.shape == (3, 2) and np.isnan(xy[1]).all()


def test_queries_carry_the_features_they_are_given_and_the_baselines_their_own():
    frame_index, split = _drive()
    no_patches = pd.DataFrame(columns=["patch_id", "night_frame_id", "split", "patch_x0", "patch_y0"])
    sources = QuerySources("root", _converted("n0", "n1"), {}, no_patches)
    sift_maps = {"sift": _map("sift")}

    def features(**conf):
        frames, inputs = plan_queries(frame_index, split, sources.converted_frames, sift_maps, **conf)
        return {(q.frame_id, q.input): q.features for q in build_queries(frames, inputs, sources)}

    own = features(baselines={"sift_dark": "sift_dark"})
    assert own[("n0", "night as is")] is None and own[("n0", "night → clahe")] is None  # each map's own
    assert own[("n0", "night as is, sift_dark")] == resolve_conf("sift_dark")
    assert own[("n1", "night as is, sift_dark")] == resolve_conf("sift_dark")
    given = features(features="sift_dark", composites={"signs": {"frame": "clahe", "patches": "clahe"}})
    assert given[("n0", "signs")] == resolve_conf("sift_dark")
    assert set(map(str, given.values())) == {str(resolve_conf("sift_dark"))}
    with pytest.raises(ValueError, match=r"queries.features \(map sift\) has orb features"):
        plan_queries(frame_index, split, {}, sift_maps, features="orb")


def test_a_query_an_input_has_no_image_of_keeps_its_frame_s_truth_fix_and_maps():
    frame_index, split = _drive()
    frames, inputs = plan_queries(
        frame_index, split, _converted("n1"), {"sift": _map()}, baselines={"sift_dark": "sift_dark"}
    )
    (q,) = [
        q
        for q in build_queries(frames, inputs, QuerySources("root", _converted("n1")))
        if (q.frame_id, q.input) == ("n0", "night → clahe")
    ]
    assert q.not_converted == "clahe converted no frame n0"
    assert q.centre == (30.0, -4.0, 1.5) and q.gps == pytest.approx((30.0, -4.0), abs=0.01)
    assert q.maps == ("sift",) and q.features is None


def test_raw_frames_are_checked_against_their_own_camera_or_the_map_s():
    frame_index, split = _drive()
    small = frame_index.assign(width=np.where(frame_index["frame_id"] == "n1", 16, 32))
    with pytest.raises(
        ValueError,
        match=r"1 query frame\(s\) are not their camera's size, e.g. n1 is "
        r"16x24 px, the map's camera 32x24 px",
    ):
        plan_queries(small, split, {}, {"sift": _map()})
    # n1 taken with a camera of its own that is 16 px wide: it passes, and its query carries it
    half = {**CAMERA, "width": 16, "params": [30.0, 30.0, 8.0, 12.0]}
    own = small.assign(camera=np.where(small["frame_id"] == "n1", "half", "cam0"))
    cameras = {"cam0": CAMERA, "half": half}
    frames, inputs = plan_queries(own, split, {}, {"sift": _map()}, cameras=cameras)
    camera = {
        q.frame_id: q.camera for q in build_queries(frames, inputs, QuerySources("root", {}, cameras=cameras))
    }
    assert camera == {"n0": CAMERA, "n1": half}
    # a frame whose camera is not known (NaN in the column) is taken with the map's
    unknown = own.assign(camera=np.where(own["frame_id"] == "n1", None, own["camera"]), width=32)
    frames, inputs = plan_queries(unknown, split, {}, {"sift": _map()}, cameras=cameras)
    camera = {
        q.frame_id: q.camera for q in build_queries(frames, inputs, QuerySources("root", {}, cameras=cameras))
    }
    assert camera == {"n0": CAMERA, "n1": None}  # None: the map's camera
    wrong = own.assign(width=np.where(own["frame_id"] == "n0", 16, own["width"]))
    with pytest.raises(ValueError, match=r"e.g. n0 is 16x24 px, its camera 'cam0' 32x24 px"):
        plan_queries(wrong, split, {}, {"sift": _map()}, cameras=cameras)


def test_bad_converted_keys_and_composites_are_named():
    frame_index, split = _drive()
    with pytest.raises(
        ValueError, match=r"converted_frames holds 1 frame\(s\) not in frame_index, e.g. \['n9'\]"
    ):
        plan_queries(frame_index, split, _converted("n0", "n9"), {"sift": _map()})
    with pytest.raises(ValueError, match=r"composites.signs: needs \{frame: <method>, patches: <method>\}"):
        plan_queries(
            frame_index, split, _converted("n0"), {"sift": _map()}, composites={"signs": {"frame": "clahe"}}
        )


def test_a_composite_pastes_this_frame_s_test_patches_only():
    patches = pd.DataFrame(
        {
            "patch_id": ["a_test", "a_train", "b_test"],
            "night_frame_id": ["n0", "n0", "n1"],
            "split": ["test", "train", "test"],
            "patch_x0": [0, 10, 20],
            "patch_y0": [0, 0, 10],
        }
    )
    converted = {f"p2p/{p}": np.full((4, 4), v, np.uint8) for p, v in [("a_test", 200), ("b_test", 100)]}
    out = paste_converted_patches(np.zeros((24, 32), np.uint8), "n0", "p2p", converted, patches)
    expected = np.zeros((24, 32), np.uint8)
    expected[0:4, 0:4] = 200
    assert np.array_equal(out, expected)


def test_maps_of_other_cameras_and_no_map_are_refused_by_name():
    frame_index, split = _drive()
    other = {"cam0": {**CAMERA, "params": [31.0, 31.0, 16.0, 12.0]}}
    with pytest.raises(
        ValueError,
        match=r"the maps' cameras differ \(orb: 1 camera\(s\), e.g. \{'cam0': \{.*31.0.*\}\}, sift: 1 "
        r"camera\(s\), e.g. \{'cam0': \{.*30.0.*\}\}\)",
    ):
        plan_queries(frame_index, split, {}, {"sift": _map(), "orb": _map("orb", other)})
    with pytest.raises(ValueError, match=r"no map to localize against \(sfm_maps is empty\)"):
        plan_queries(frame_index, split, {}, {})
