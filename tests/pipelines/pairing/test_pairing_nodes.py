"""Node-level tests of the ``pairing`` pipeline on the test profile's tiny synthetic drive."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest
from tests.support import ingest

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
    pairs = pd.DataFrame({"night_frame_id": ["n"], "day_frame_id": [None], "gps_distance_m": [np.nan],
                          "inliers": [0], "homography": [[np.nan] * 9], "status": ["unpaired"]})
    metrics = evaluate_pairs(pairs, pairs, index, None, params)
    assert metrics["truth"] is None and metrics["status"]["unpaired"] == 1


def test_gps_baseline_takes_the_nearest_fix(drive):
    index, _, params = drive
    base = pair_by_gps_only(index, params)
    assert base["day_frame_id"].notna().all() and (base["gps_distance_m"] >= 0).all()
