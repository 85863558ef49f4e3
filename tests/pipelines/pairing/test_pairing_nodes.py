"""Node-level tests of the ``pairing`` pipeline on the test profile's tiny synthetic drive."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest
from tests.support import ingest

from night_pipeline.pairing.metrics import correct_share
from night_pipeline.pairing.pairing import PAIR_COLUMNS
from night_pipeline.pipelines.pairing.nodes import (
    evaluate_pairs,
    pair_by_gps_only,
    pair_night_with_control_day,
    pair_night_with_day,
)
from night_pipeline.pipelines.synthetic.nodes import (
    build_synthetic_world,
    compute_nearest_day_truth,
    describe_cameras,
    plan_synthetic_traversals,
    render_synthetic_frames,
    validate_synthetic_parameters,
)
from night_pipeline.stages import StageSkipped


@pytest.fixture(scope="module")
def drive(tmp_path_factory, test_parameters):
    """The tiny drive rendered, ingested; returns (frame_index, truth, pairing params)."""
    params = copy.deepcopy(test_parameters["synthetic"])
    root = tmp_path_factory.mktemp("pairing") / "raw"
    params["raw_root"] = str(root)
    spec = validate_synthetic_parameters(params)
    world = build_synthetic_world(spec)
    plan = plan_synthetic_traversals(spec, world)
    traversals, metadata, _, _ = render_synthetic_frames(spec, world, plan)
    truth = compute_nearest_day_truth(traversals, metadata)
    ing = {**test_parameters["ingestion"], "raw_root": str(root)}
    index, _ = ingest(traversals, metadata, ing, describe_cameras(spec))
    pairing = {**copy.deepcopy(test_parameters["pairing"]), "raw_root": str(root)}
    return index, truth, pairing


def test_pairs_follow_the_contract_and_beat_the_gps_baseline(drive):
    index, truth, params = drive
    pairs = pair_night_with_day(index, params)
    night = index[index["condition"] == "night"]
    assert list(pairs.columns) == PAIR_COLUMNS
    assert pairs["night_frame_id"].tolist() == night["frame_id"].tolist()
    assert set(pairs["status"]) <= {"verified", "unverified", "unpaired"}
    assert pairs["day_frame_id"].dropna().str.startswith("day_1").all()  # the first day traversal
    assert pairs["homography"].map(len).eq(9).all()
    verified = pairs[pairs["status"] == "verified"]
    assert len(verified) >= len(pairs) // 2
    assert (verified["inliers"] >= params["min_inliers"]).all()
    assert np.isfinite(np.stack(verified["homography"].to_numpy())).all()
    metrics = evaluate_pairs(pairs, pair_by_gps_only(index, params), index, truth, params)
    share, base = metrics["truth"]["pipeline"]["share"], metrics["truth"]["gps_baseline"]["share"]
    assert metrics["truth"]["pipeline"]["evaluated"] == len(night)
    assert share >= 0.85 and share > base
    assert sum(metrics["status"].values()) == len(night)
    # the baseline's own value: the nearest fixes computed here (haversine), scored by the same rule;
    # on this drive 13 of 59 night frames (GPS noise of a few metres against frames ~2 m apart)
    day = index[index["traversal"] == "day_1"]
    nearest = _nearest_fixes(night, day)
    ev = {k: metrics["truth"][k] for k in ("max_distance_m", "max_angle_deg")}
    assert ev == {"max_distance_m": 3.0, "max_angle_deg": 10.0}  # conf/test's 3 m, the default 10 degrees
    on_truth = truth[(truth["day_traversal"] == "day_1") & truth["night_frame_id"].isin(night["frame_id"])]
    assert metrics["truth"]["gps_baseline"] == correct_share(nearest, on_truth, day, **ev)
    assert metrics["truth"]["gps_baseline"] == {"share": 13 / 59, "evaluated": 59, "correct": 13}
    assert metrics["truth"]["ratio_pipeline_to_baseline"] == pytest.approx(share / (13 / 59))


def test_without_gps_pairing_falls_back_to_retrieval(drive):
    index, truth, params = drive
    blind = index.copy()
    blind[["latitude", "longitude"]] = np.nan
    blind["gps_valid"] = False
    pairs = pair_night_with_day(blind, params)
    assert pairs["status"].ne("unpaired").all()
    assert pairs["gps_distance_m"].isna().all()
    metrics = evaluate_pairs(pairs, pair_by_gps_only(blind, params), blind, truth, params)
    assert metrics["truth"]["pipeline"]["share"] >= 0.8
    assert metrics["truth"]["gps_baseline"]["share"] == 0.0  # no fix, no baseline


def test_night_frames_far_from_every_day_fix_are_unpaired(drive):
    index, _, params = drive
    moved = index.copy()
    night = moved["condition"] == "night"
    moved.loc[night, "latitude"] += 0.01  # about a kilometre north
    pairs = pair_night_with_day(moved, params)
    assert pairs["status"].eq("unpaired").all() and pairs["day_frame_id"].isna().all()
    assert np.isnan(np.stack(pairs["homography"].to_numpy())).all()


def test_reference_traversal_parameter(drive):
    index, _, params = drive
    pairs = pair_night_with_day(index, {**params, "reference_traversal": "day_2"})
    assert pairs["day_frame_id"].dropna().str.startswith("day_2").all()
    with pytest.raises(ValueError, match="reference_traversal='day_9'"):
        pair_night_with_day(index, {**params, "reference_traversal": "day_9"})


def test_the_control_day_pairing_pairs_every_night_frame_with_the_other_day_drive(drive):
    index, truth, params = drive
    pairs = pair_night_with_control_day(index, params, {"traversal": "day_2"})
    assert pairs["night_frame_id"].tolist() == index.loc[index["condition"] == "night", "frame_id"].tolist()
    assert pairs["day_frame_id"].dropna().str.startswith("day_2").all()
    as_reference = {**params, "reference_traversal": "day_2"}  # scored as pairing scores its reference
    metrics = evaluate_pairs(pairs, pair_by_gps_only(index, as_reference), index, truth, as_reference)
    assert metrics["truth"]["pipeline"]["share"] >= 0.8
    for control in (None, "day_9"):
        with pytest.raises(StageSkipped, match="control_day.traversal"):
            pair_night_with_control_day(index, params, {"traversal": control})
    with pytest.raises(ValueError, match="pairing's reference traversal"):
        pair_night_with_control_day(index, params, {"traversal": "day_1"})


def test_metrics_without_truth(drive):
    index, _, params = drive
    pairs = pd.DataFrame(
        {
            "night_frame_id": ["n"],
            "day_frame_id": [None],
            "gps_distance_m": [np.nan],
            "inliers": [0],
            "homography": [[np.nan] * 9],
            "status": ["unpaired"],
        }
    )
    metrics = evaluate_pairs(pairs, pairs, index, None, params)
    assert metrics["truth"] is None and metrics["status"]["unpaired"] == 1


def _nearest_fixes(night: pd.DataFrame, day: pd.DataFrame) -> pd.DataFrame:
    """Each night fix's nearest day fix by great-circle distance, a brute-force search over every
    pair (not the pipeline's local projection and KD-tree)."""
    lat0, lon0 = (np.radians(night[c].to_numpy(float))[:, None] for c in ("latitude", "longitude"))
    lat1, lon1 = (np.radians(day[c].to_numpy(float))[None] for c in ("latitude", "longitude"))
    a = np.sin((lat1 - lat0) / 2) ** 2 + np.cos(lat0) * np.cos(lat1) * np.sin((lon1 - lon0) / 2) ** 2
    metres = 2 * 6_371_008.8 * np.arcsin(np.sqrt(a))
    pick = metres.argmin(1)
    return pd.DataFrame(
        {
            "night_frame_id": night["frame_id"].to_numpy(),
            "day_frame_id": day["frame_id"].to_numpy()[pick],
            "gps_distance_m": metres[np.arange(len(night)), pick],
        }
    )


def test_gps_baseline_takes_the_nearest_fix(drive):
    index, _, params = drive
    night = index[index["condition"] == "night"].sort_values(["traversal", "seq"])
    day = index[(index["traversal"] == "day_1") & index["gps_valid"]]  # pairing's reference drive
    expected = _nearest_fixes(night, day)
    base = pair_by_gps_only(index, params)
    assert base["night_frame_id"].tolist() == expected["night_frame_id"].tolist()
    assert base["day_frame_id"].tolist() == expected["day_frame_id"].tolist()
    assert base["gps_distance_m"].to_numpy() == pytest.approx(expected["gps_distance_m"].to_numpy(), abs=0.01)
    assert 0 < base["gps_distance_m"].median() < 10  # metres, not degrees or kilometres
    # a day frame whose fix is invalid is never the nearest, even where it lies on the night fix
    first = base.iloc[0]
    hidden = index.copy()
    hidden.loc[hidden["frame_id"] == first["day_frame_id"], "gps_valid"] = False
    again = pair_by_gps_only(hidden, params).iloc[0]
    assert again["day_frame_id"] != first["day_frame_id"]
    assert again["gps_distance_m"] > first["gps_distance_m"]
