"""Known answers for localization against the map, and for its evaluation."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from night_pipeline.geometry import quaternion_to_rotation, rotation_angle_deg
from night_pipeline.mapping import localize as loc
from night_pipeline.mapping.evaluate import per_frame_errors, summarise_localization
from night_pipeline.mapping.features import extract


def test_a_query_at_a_known_pose_is_localized_within_5_cm_and_half_a_degree(wall_map, wall):
    sfm, _ = wall_map
    centre, rotation = wall.pose_at(3.3, y=0.4, heading_deg=93.0)
    query = extract(wall.render(wall.texture(0), centre, rotation), wall.FAST_SIFT)
    for frames in (
        loc.retrieve_nearest(sfm, centre, 3),
        loc.retrieve(sfm, _descriptor(wall, centre, rotation), 3),
    ):
        res = loc.localize(query, sfm, frames)
        assert res.status == "localized" and res.inliers > 100
        assert np.linalg.norm(np.array(res.pose[:3]) - centre) < 0.05
        assert rotation_angle_deg(quaternion_to_rotation(np.array(res.pose[3:])), rotation) < 0.5


def _descriptor(wall, centre, rotation):
    from night_pipeline.pairing.retrieval import global_descriptor

    return global_descriptor(wall.render(wall.texture(0), centre, rotation))


def test_retrieval_ranks_the_map_frames_of_the_same_place_first(wall_map, wall):
    sfm, _ = wall_map
    centre, rotation = wall.pose_at(5.0)
    assert loc.retrieve(sfm, _descriptor(wall, centre, rotation), 1) == ["day_1_00005"]
    assert loc.retrieve_nearest(sfm, np.array([6.9, 0.0, 1.5]), 2) == ["day_1_00007", "day_1_00006"]


def test_a_query_without_overlap_fails_with_its_reason(wall_map, wall):
    sfm, _ = wall_map
    centre, rotation = wall.pose_at(3.0)
    other = extract(wall.render(wall.texture(7), centre, rotation), wall.FAST_SIFT)
    res = loc.localize(other, sfm, loc.retrieve_nearest(sfm, centre, 3))
    assert res.status == "failed" and res.reason in {loc.TOO_FEW_MATCHES, loc.TOO_FEW_INLIERS}
    assert np.isnan(res.pose).all()
    empty = loc.localize(extract(np.zeros((240, 320), np.uint8), wall.FAST_SIFT), sfm, ["day_1_00003"])
    assert (empty.status, empty.reason, empty.matches_2d3d) == ("failed", loc.TOO_FEW_MATCHES, 0)


def test_localize_query_reports_one_row_per_retrieval_and_checks_the_size(wall_map, wall):
    sfm, _ = wall_map
    centre, rotation = wall.pose_at(2.0)
    image = wall.render(wall.texture(0), centre, rotation)
    q = loc.Query(
        "q1",
        "day as is",
        {"detector": "sift", "max_keypoints": 1500, "contrast_threshold": 0.04},
        tuple(centre),
        image=image,
    )
    rows = loc.localize_query(q, sfm=sfm, k=3)
    assert [r["retrieval"] for r in rows] == ["gps_prior", "global", "oracle"]
    assert rows[0]["reason"] == loc.NO_GPS_FIX  # neither the query nor the map has a fix here
    assert all(r["status"] == "localized" and abs(r["x"] - 2.0) < 0.05 for r in rows[1:])
    small = loc.Query("q2", "night → x", q.features, tuple(centre), image=image[:120, :160])
    with pytest.raises(
        ValueError, match=r"query 'night → x' of q2 is 160x120 px, the map's camera is 320x240"
    ):
        loc.localize_query(small, sfm=sfm)


def test_each_retrieval_retrieves_what_its_name_says(wall_map, wall):
    """The image shows x = 2, the query's GPS fix says x = 6, its true pose is x = 4: global
    retrieval follows the image, GPS-prior the fix, oracle the truth."""
    sfm, _ = wall_map
    centre, rotation = wall.pose_at(4.0)
    image_centre, _ = wall.pose_at(2.0)
    offset = np.array([250.0, -40.0])  # fixes live in their own metres (the GPS origin's), not the map's
    map_gps = sfm.frames[["x", "y"]].to_numpy(float) + offset
    q = loc.Query(
        "q",
        "night → x",
        wall.FAST_SIFT,
        tuple(centre),
        image=wall.render(wall.texture(0), image_centre, rotation),
        gps=tuple(np.array([6.0, 0.0]) + offset),
    )
    rows = loc.localize_query(q, sfm, map_gps=map_gps, k=3, retrievals=["gps_prior", "global", "oracle"])
    top = {r["retrieval"]: r["retrieved"].split()[0] for r in rows}
    assert top == {"global": "day_1_00002", "gps_prior": "day_1_00006", "oracle": "day_1_00004"}
    assert set(rows[0]["retrieved"].split()) == {"day_1_00005", "day_1_00006", "day_1_00007"}
    by = {r["retrieval"]: r for r in rows}
    assert by["global"]["status"] == "localized" and abs(by["global"]["x"] - 2.0) < 0.05  # the image's place


def test_a_frame_without_a_fix_fails_gps_prior_retrieval_and_only_that(wall_map, wall):
    sfm, _ = wall_map
    centre, rotation = wall.pose_at(3.0)
    image = wall.render(wall.texture(0), centre, rotation)
    q = loc.Query("q", "day as is", wall.FAST_SIFT, tuple(centre), image=image)
    map_gps = sfm.frames[["x", "y"]].to_numpy(float, copy=True)
    map_gps[3] = np.nan  # a map frame without a valid fix is never retrieved by GPS
    rows = {r["retrieval"]: r for r in loc.localize_query(q, sfm, map_gps=map_gps, k=2)}
    assert (rows["gps_prior"]["status"], rows["gps_prior"]["reason"]) == ("failed", loc.NO_GPS_FIX)
    assert rows["gps_prior"]["retrieved"] == "" and np.isnan(rows["gps_prior"]["fallback_x"])
    assert rows["global"]["status"] == rows["oracle"]["status"] == "localized"
    with_fix = loc.localize_query(
        loc.Query("q", "day as is", wall.FAST_SIFT, tuple(centre), image=q.image, gps=(3.2, 0.0)),
        sfm,
        map_gps=map_gps,
        k=2,
        retrievals=["gps_prior"],
    )
    assert with_fix[0]["retrieved"] == "day_1_00004 day_1_00002"
    every = loc.retrieve_by_gps(sfm, map_gps, np.array([3.2, 0.0]), k=20)
    assert len(every) == len(sfm.frames) - 1 and "day_1_00003" not in every


def test_a_failed_query_carries_hlocs_fallback_pose_and_an_unconverted_one_fails_without_work(wall_map, wall):
    sfm, _ = wall_map
    centre, rotation = wall.pose_at(3.0)
    other = wall.render(wall.texture(7), centre, rotation)  # another facade: no match to the map
    query = loc.Query("q", "night → x", wall.FAST_SIFT, tuple(centre), image=other)
    (row,) = loc.localize_query(query, sfm, k=3, retrievals=["oracle"])
    assert row["status"] == "failed" and row["retrieved"].split()[0] == "day_1_00003"
    truth = sfm.frames.set_index("frame_id").loc["day_1_00003"]
    assert [row[f"fallback_{c}"] for c in loc.POSE] == pytest.approx(truth[loc.POSE].tolist())
    why = "x converted no frame q"
    missing = loc.Query("q", "night → x", wall.FAST_SIFT, tuple(centre), not_converted=why)
    rows = loc.localize_query(missing, sfm, k=3)
    assert [(r["retrieval"], r["status"], r["reason"], r["keypoints"]) for r in rows] == [
        (how, "failed", loc.NOT_CONVERTED, 0) for how in loc.RETRIEVALS
    ]
    with pytest.raises(ValueError, match=r"retrievals: \['gps'\] not among"):
        loc.localize_query(missing, sfm, retrievals=["gps"])


def _records():
    # four frames in two places; "a" is exact on three and fails on one, "b" is 1 m off everywhere
    # on the sift map and exact everywhere on the orb map
    frames = pd.DataFrame(
        {
            "frame_id": list("pqrs"),
            "traversal": "night_1",
            "condition": "night",
            "place_id": ["P1", "P1", "P2", "P2"],
            "x": 0.0,
            "y": [0.0, 1, 2, 3],
            "z": 0.0,
            "qw": 1.0,
            "qx": 0.0,
            "qy": 0.0,
            "qz": 0.0,
        }
    )
    rows = []
    for features, (_, f), name in itertools.product(("sift", "orb"), frames.iterrows(), ("a", "b")):
        failed = name == "a" and f["frame_id"] == "s"
        off = float(name == "b" and features == "sift")
        pose = [np.nan] * 7 if failed else [f["x"] + off, f["y"], 0.0, 1.0, 0.0, 0.0, 0.0]
        # the failed query's top retrieved map frame stands 3 m from it (hloc's fallback pose)
        fallback = [f["x"] + 3.0, f["y"], 0.0, 1.0, 0.0, 0.0, 0.0] if failed else [np.nan] * 7
        rows.append(
            {
                "frame_id": f["frame_id"],
                "input": name,
                "features": features,
                "retrieval": "global",
                "status": "failed" if failed else "localized",
                "reason": loc.TOO_FEW_MATCHES if failed else "",
                **dict(zip(loc.POSE, pose, strict=True)),
                **{f"fallback_{c}": v for c, v in zip(loc.POSE, fallback, strict=True)},
            }
        )
    return pd.DataFrame(rows), frames


def test_failures_count_as_infinite_errors_and_the_table_compares_on_the_same_frames():
    records, frames = _records()
    per_frame = per_frame_errors(records, frames)
    a = per_frame[(per_frame["input"] == "a") & (per_frame["features"] == "sift")].set_index("frame_id")
    assert a.loc["p", "translation_error_m"] == 0 and np.isinf(a.loc["s", "translation_error_m"])
    both = summarise_localization(
        per_frame,
        thresholds=[[0.25, 2.0], [5.0, 10.0]],
        references=["b"],
        comparison_threshold=[0.25, 2.0],
        feature_reference="sift",
        n_boot=200,
    )
    assert both[["features", "input"]].values.tolist() == [
        ["orb", "a"],
        ["orb", "b"],
        ["sift", "a"],
        ["sift", "b"],
    ]
    # each map's rows compare inputs on that map's queries only: "b" is exact on the orb map
    orb = both[both["features"] == "orb"].set_index("input")
    assert (
        orb.loc["a", "vs_b_difference"] == pytest.approx(-0.25) and orb.loc["b", "within_0.25m_2deg"] == 1.0
    )
    assert orb.loc["a", "frames"] == 4
    # and each input on the orb map against the same input on the sift map (the feature reference)
    assert (
        orb.loc["b", "vs_sift_features_difference"] == 1.0
        and orb.loc["a", "vs_sift_features_difference"] == 0
    )
    assert orb.loc["b", "vs_sift_features_lo"] <= 1.0 <= orb.loc["b", "vs_sift_features_hi"]
    assert both.loc[both["features"] == "sift", "vs_sift_features_difference"].isna().all()
    table = both[both["features"] == "sift"].set_index("input")
    assert table.loc["a", "failures"] == 1 and table.loc["a", "failures_too_few_2d3d_matches"] == 1
    assert table.loc["a", "within_0.25m_2deg"] == 0.75 and table.loc["b", "within_0.25m_2deg"] == 0.0
    assert table.loc["b", "within_5m_10deg"] == 1.0 and table.loc["a", "within_5m_10deg"] == 0.75
    assert table.loc["a", "median_translation_m"] == 0.0 and table.loc["b", "median_translation_m"] == 1.0
    assert table.loc["a", "vs_b_difference"] == pytest.approx(0.75)
    assert table.loc["b", "vs_b_difference"] == 0.0
    assert table.loc["a", "places"] == 2 and table.loc["a", "vs_b_lo"] <= 0.75 <= table.loc["a", "vs_b_hi"]
    # the failure keeps infinite errors in the main shares; with hloc's fallback it is 3 m off
    assert a.loc["s", "translation_error_with_fallback_m"] == pytest.approx(3.0)
    assert a.loc["p", "translation_error_with_fallback_m"] == 0.0
    assert table.loc["a", "within_5m_10deg_with_fallback"] == 1.0
    assert table.loc["a", "within_5m_10deg"] == 0.75
    assert table.loc["a", "within_0.25m_2deg_with_fallback"] == 0.75
    assert table.loc["a", "frames"] == table.loc["a", "images"] == 4
    for label in ("within_0.25m_2deg", "within_5m_10deg"):
        assert table.loc["a", f"{label}_lo"] <= table.loc["a", label] <= table.loc["a", f"{label}_hi"]
    # two places: no Wilcoxon p is reported below six (it could never fall under 0.05)
    assert np.isnan(table.loc["a", "vs_b_wilcoxon_p"])


def test_several_maps_share_one_extraction_per_configuration(wall_map, wall, monkeypatch):
    """Two maps of one configuration: the query's features and global descriptor are computed once
    and serve both maps and every retrieval; ``maps`` picks the maps, and features of another
    descriptor family than a map's are refused."""
    sfm, _ = wall_map
    calls = {"extract": 0, "global": 0}

    def counting(name, real):
        def wrapped(*args, **kwargs):
            calls[name] += 1
            return real(*args, **kwargs)

        return wrapped

    monkeypatch.setattr(loc, "extract", counting("extract", loc.extract))
    monkeypatch.setattr(loc, "global_descriptor", counting("global", loc.global_descriptor))
    centre, rotation = wall.pose_at(3.0)
    image = wall.render(wall.texture(0), centre, rotation)
    q = loc.Query("q", "day as is", None, tuple(centre), image=image)
    rows = loc.localize_query(q, {"one": sfm, "two": sfm}, k=3, retrievals=["global", "oracle"])
    assert [(r["features"], r["retrieval"]) for r in rows] == [
        ("one", "global"),
        ("one", "oracle"),
        ("two", "global"),
        ("two", "oracle"),
    ]
    assert calls == {"extract": 1, "global": 1}
    assert all(r["status"] == "localized" and abs(r["x"] - 3.0) < 0.05 for r in rows)
    assert rows[0]["keypoints"] == rows[2]["keypoints"] > 0
    only = loc.localize_query(replace(q, maps=("two",)), {"one": sfm, "two": sfm}, k=3)
    assert {r["features"] for r in only} == {"two"}
    with pytest.raises(ValueError, match=r"names maps \['three'\]"):
        loc.localize_query(replace(q, maps=("three",)), {"one": sfm}, k=3)
    with pytest.raises(ValueError, match=r"has orb features \(binary descriptors\)"):
        loc.localize_query(replace(q, features="orb"), {"one": sfm}, k=3)


def test_the_paired_interval_is_the_hull_of_the_t_and_mover_intervals_over_places():
    """The table's paired interval (each input against a reference on the same frames) is
    statistics.paired_share_interval over places, not the cluster t interval alone, which covers
    0.89 at 4 places (tests/evaluation/test_interval_coverage.py)."""
    from night_pipeline.evaluation.statistics import cluster_t_interval, paired_share_interval

    records, frames = _records()
    per_frame = per_frame_errors(records, frames)
    table = summarise_localization(
        per_frame, thresholds=[[0.25, 2.0]], references=["b"], comparison_threshold=[0.25, 2.0], n_boot=200
    )
    table = table[table["features"] == "sift"].set_index("input")
    sift = per_frame[per_frame["features"] == "sift"]
    ok = {
        name: g.set_index("frame_id")
        .sort_index()
        .eval("translation_error_m <= 0.25 and rotation_error_deg <= 2.0")
        for name, g in sift.groupby("input")
    }
    places = sift[sift["input"] == "a"].set_index("frame_id").sort_index()["place_id"].to_numpy()
    a, b = ok["a"].to_numpy(float), ok["b"].to_numpy(float)
    expected = paired_share_interval(a, b, places, 0.95)
    got = (table.loc["a", "vs_b_difference"], table.loc["a", "vs_b_lo"], table.loc["a", "vs_b_hi"])
    assert got == pytest.approx(expected)
    # and it differs from the t interval alone on these frames (so the test tells them apart)
    assert cluster_t_interval(a - b, places, 0.95)[1:] != pytest.approx(expected[1:])
