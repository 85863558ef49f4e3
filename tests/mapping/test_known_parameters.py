"""Every parameter of the map build, the matcher, PnP and retrieval reaches the library it configures.

The wall scene's views are exact, so any threshold still builds a map and localizes a query: a
parameter dropped on its way (a default used instead) passes every test that only checks the
answer. Here a spy records what pycolmap (or the matcher, or the descriptor) received, and a
change of the parameter changes a count. Only public functions are called (``build_map``,
``localize_query``, ``localize``); the spies wrap the library calls they make.
"""

from __future__ import annotations

import json

import numpy as np
import pycolmap
import pytest

from night_pipeline.mapping import localize as loc
from night_pipeline.mapping import matching
from night_pipeline.mapping.features import extract
from night_pipeline.mapping.sfm_map import SfMMap, build_map
from night_pipeline.pairing import retrieval

NON_DEFAULT = {
    "matcher": {"ratio": 0.6, "mutual": False},
    "pairs": {"max_pairs_per_frame": 2},
    "max_epipolar_px": 1.5,
    "triangulation": {"min_angle_deg": 2.5, "max_reprojection_px": 3.0},
    "retrieval": {"size": (64, 48), "cells": 4, "orientations": 6},
}


@pytest.fixture(scope="module")
def spied_build(wall_scene, wall, tmp_path_factory):
    """A map of the wall scene built with every setting off its default, and what the libraries got."""
    seen = {"triangulate": [], "match": [], "descriptor": [], "epipolar": []}
    real_triangulate, real_match, real_descriptor = (
        pycolmap.triangulate_points,
        matching.match_descriptors,
        retrieval.global_descriptor,
    )

    def triangulate(reference, db, image_path, out, options):
        seen["triangulate"].append(
            {
                "min_angle": options.triangulation.min_angle,
                "filter_max_reproj_error": options.mapper.filter_max_reproj_error,
                "filter_min_tri_angle": options.mapper.filter_min_tri_angle,
                "num_threads": options.num_threads,
            }
        )
        return real_triangulate(reference, db, image_path, out, options=options)

    def match(desc0, desc1, **kw):
        seen["match"].append(kw)
        return real_match(desc0, desc1, **kw)

    def descriptor(image, **kw):
        seen["descriptor"].append(kw)
        return real_descriptor(image, **kw)

    mp = pytest.MonkeyPatch()
    mp.setattr(pycolmap, "triangulate_points", triangulate)
    mp.setattr(matching, "match_descriptors", match)
    from night_pipeline.mapping import sfm_map

    mp.setattr(sfm_map, "global_descriptor", descriptor)
    real_epipolar = sfm_map.epipolar_errors

    def epipolar(F, pts0, pts1):
        seen["epipolar"].append(real_epipolar(F, pts0, pts1))
        return seen["epipolar"][-1]

    mp.setattr(sfm_map, "epipolar_errors", epipolar)
    out = tmp_path_factory.mktemp("spied_map") / "map"
    try:
        stats = build_map(
            wall_scene["frames"],
            wall_scene["root"],
            wall.INTRINSICS,
            out,
            features=wall.FAST_SIFT,
            min_points=10,
            progress=False,
            name="day_1",
            **NON_DEFAULT,
        )
    finally:
        mp.undo()
    return SfMMap(out), stats, seen


def test_the_map_builds_triangulation_thresholds_reach_pycolmap(spied_build, wall_map):
    _, stats, seen = spied_build
    assert seen["triangulate"] == [
        {"min_angle": 2.5, "filter_max_reproj_error": 3.0, "filter_min_tri_angle": 2.5, "num_threads": 1}
    ]
    # and they change the map: the default map (1.5 degrees, 4 px) keeps more points
    _, default_stats = wall_map
    assert stats["points3D"] < default_stats["points3D"]


def test_the_map_builds_matcher_pairs_and_epipolar_settings_reach_their_steps(spied_build, wall_map):
    sfm, stats, seen = spied_build
    assert seen["match"] and all(kw == {"ratio": 0.6, "mutual": False} for kw in seen["match"])
    _, default_stats = wall_map
    # 9 frames 1 m apart: 2 pairs per frame instead of 4 (pairs are unordered: fewer than 9 x 2)
    assert stats["pairs"] < default_stats["pairs"] and stats["pairs"] <= 9 * 2
    assert len(seen["match"]) == stats["pairs"]  # one call per map pair: every pair matched with them
    info = json.loads((sfm.path / "map.json").read_text())
    assert info["matcher"] == {"ratio": 0.6, "mutual": False} and info["pairs"]["max_pairs_per_frame"] == 2
    # max_epipolar_px: the kept matches are exactly those within 1.5 px of their epipolar line
    errors = seen["epipolar"]
    assert stats["verified_matches"] == sum(int((e <= 1.5).sum()) for e in errors)
    assert sum(int(((e > 1.5) & (e <= 4.0)).sum()) for e in errors) > 0  # the default 4 px would keep more


def test_the_map_builds_retrieval_settings_reach_the_descriptor_and_the_queries(spied_build, wall):
    sfm, _, seen = spied_build
    expected = {"size": (64, 48), "cells": 4, "orientations": 6}
    assert len(seen["descriptor"]) == len(sfm.frames) and all(
        {k: tuple(v) if k == "size" else v for k, v in kw.items()} == expected for kw in seen["descriptor"]
    )
    # HOG of a 64x48 image in 4-px cells (16 x 12), 2x2-cell blocks (15 x 11), 6 orientations
    # (the default, 128x96 in 8-px cells with 9, would give 15 x 11 x 4 x 9 = 5,940 values)
    assert sfm.retrieval_descriptors.shape == (len(sfm.frames), 15 * 11 * 4 * 6)
    # a query's global descriptor is computed with the map's own settings (or top_k could not compare)
    centre, rotation = wall.pose_at(4.0)
    query = loc.Query(
        "q", "day as is", wall.FAST_SIFT, tuple(centre), image=wall.render(wall.texture(0), centre, rotation)
    )
    mp, got = pytest.MonkeyPatch(), []
    mp.setattr(
        loc,
        "global_descriptor",
        lambda image, **kw: got.append(kw) or retrieval.global_descriptor(image, **kw),
    )
    try:
        (row,) = loc.localize_query(query, sfm, k=2, retrievals=["global"])
    finally:
        mp.undo()
    assert [{k: tuple(v) if k == "size" else v for k, v in kw.items()} for kw in got] == [expected]
    assert row["retrieved"].split()[0] == "day_1_00004"


def _query(wall, x=3.3):
    centre, rotation = wall.pose_at(x, y=0.4, heading_deg=93.0)
    image = wall.render(wall.texture(0), centre, rotation)
    return loc.Query("q", "day as is", wall.FAST_SIFT, tuple(centre), image=image), centre


def test_the_matcher_settings_of_map_localization_reach_the_matcher_and_change_the_matches(wall_map, wall):
    sfm, _ = wall_map
    query, _ = _query(wall)
    got: list[dict] = []
    mp = pytest.MonkeyPatch()
    real = matching.match_descriptors
    mp.setattr(matching, "match_descriptors", lambda a, b, **kw: got.append(kw) or real(a, b, **kw))
    try:
        counts = {}
        for match in ({}, {"ratio": 0.5}, {"ratio": 0.95, "mutual": False}):
            got.clear()
            (row,) = loc.localize_query(query, sfm, k=3, retrievals=["oracle"], match=match)
            assert got and all(kw == {**loc.MATCH_DEFAULTS, **match} for kw in got), match
            counts[json.dumps(match)] = row["matches_2d3d"]
    finally:
        mp.undo()
    default, strict, loose = counts.values()
    assert strict < default < loose  # a lower ratio keeps fewer matches, no mutual check more


def test_the_pnp_threshold_reaches_pycolmap_and_min_counts_decide_the_failure(wall_map, wall):
    sfm, _ = wall_map
    query, centre = _query(wall)
    got: list[dict] = []
    mp = pytest.MonkeyPatch()
    real = pycolmap.estimate_and_refine_absolute_pose

    def estimate(points2d, points3d, camera, options, *a, **kw):
        got.append({"max_error": options.ransac.max_error, "camera": camera.params.tolist()})
        return real(points2d, points3d, camera, options, *a, **kw)

    mp.setattr(pycolmap, "estimate_and_refine_absolute_pose", estimate)
    try:
        (row,) = loc.localize_query(query, sfm, k=3, retrievals=["oracle"], pose={"max_error_px": 3.5})
        assert [g["max_error"] for g in got] == [3.5] and row["status"] == "localized"
        assert got[0]["camera"] == pytest.approx(
            [sfm.intrinsics.fx, sfm.intrinsics.fy, sfm.intrinsics.cx, sfm.intrinsics.cy]
        )
        n, inliers = row["matches_2d3d"], row["inliers"]
        got.clear()
        (few,) = loc.localize_query(query, sfm, k=3, retrievals=["oracle"], pose={"min_inliers": inliers + 1})
        assert (few["status"], few["reason"], few["inliers"]) == ("failed", loc.TOO_FEW_INLIERS, inliers)
        assert [g["max_error"] for g in got] == [loc.POSE_DEFAULTS["max_error_px"]]
        got.clear()
        (none,) = loc.localize_query(query, sfm, k=3, retrievals=["oracle"], pose={"min_matches": n + 1})
        assert (none["status"], none["reason"], none["matches_2d3d"]) == ("failed", loc.TOO_FEW_MATCHES, n)
        assert got == []  # too few matches: pycolmap is never asked
        (exact,) = loc.localize_query(
            query, sfm, k=3, retrievals=["oracle"], pose={"min_matches": n, "min_inliers": inliers}
        )
        assert exact["status"] == "localized"  # the bounds are inclusive
    finally:
        mp.undo()


def test_k_map_frames_are_retrieved_by_each_retrieval(wall_map, wall):
    sfm, _ = wall_map
    query, _ = _query(wall)
    query = loc.Query(
        query.frame_id, query.input, query.features, query.centre, image=query.image, gps=(3.3, 0.4)
    )
    map_gps = sfm.frames[["x", "y"]].to_numpy(float)
    for k in (1, 4):
        rows = loc.localize_query(query, sfm, map_gps=map_gps, k=k)
        assert {r["retrieval"]: len(r["retrieved"].split()) for r in rows} == dict.fromkeys(loc.RETRIEVALS, k)
    # the k nearest the true centre (3.3, 0.4): frames 3, 4, 2, 5 along the wall
    (oracle,) = loc.localize_query(query, sfm, k=4, retrievals=["oracle"])
    assert oracle["retrieved"].split() == ["day_1_00003", "day_1_00004", "day_1_00002", "day_1_00005"]


def test_match_settings_passed_to_localize_reach_the_matcher(wall_map, wall):
    """localize (the function a notebook calls) splits its options between the matcher and PnP."""
    sfm, _ = wall_map
    query, centre = _query(wall)
    feats = extract(query.image, wall.FAST_SIFT)
    frames = loc.retrieve_nearest(sfm, np.asarray(centre), 3)
    a = loc.localize(feats, sfm, frames, ratio=0.5, max_error_px=12.0)
    b = loc.localize(feats, sfm, frames)
    assert a.matches_2d3d < b.matches_2d3d and a.status == b.status == "localized"
