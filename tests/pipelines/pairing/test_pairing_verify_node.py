"""The pairing node with ``pairing.verify.features``: on the real Aachen sample (one night frame,
three day frames of its shop front, no GPS) ORB on CLAHE frames leaves the night frame unverified,
and ALIKED + LightGlue verifies it, with the same candidates and the same inlier threshold."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest
from tests.support import REALDATA, ingest, require_realdata, sample_layout

from night_pipeline.pipelines.pairing.nodes import pair_night_with_day

AACHEN = REALDATA / "aachen_sample"


@pytest.fixture(scope="module")
def aachen(tmp_path_factory, test_parameters):
    """The Aachen sample in the raw layout, ingested; returns (frame_index, pairing params)."""
    require_realdata(AACHEN)
    root = tmp_path_factory.mktemp("aachen") / "raw"
    sample_layout(root, AACHEN, "ref")
    metadata = {t: pd.read_csv(root / t / "metadata.csv") for t in ("day", "night")}
    ing = {**test_parameters["ingestion"], "raw_root": str(root)}
    index, _ = ingest(pd.read_csv(root / "traversals.csv"), metadata, ing)
    params = {**copy.deepcopy(test_parameters["pairing"]), "raw_root": str(root)}
    return index, params


def test_the_learned_configuration_verifies_the_real_night_frame_that_orb_leaves_unverified(aachen):
    index, params = aachen
    assert params["verify"] == {"features": "orb_clahe"}  # the default: committed results unchanged
    assert params["min_inliers"] == 10  # the test profile's threshold, for both
    orb = pair_night_with_day(index, params)
    assert orb[["night_frame_id", "status", "inliers"]].to_dict("records") == [
        {"night_frame_id": "night_query", "status": "unverified", "inliers": 0}
    ]
    learned = pair_night_with_day(index, {**params, "verify": {"features": "aliked_lightglue"}})
    row = learned.iloc[0]
    assert row["status"] == "verified" and row["inliers"] >= 120, row  # 156 measured
    # the same candidate, the global descriptor's first: ORB also tried its neighbours ref0 and ref2
    assert orb.at[0, "day_frame_id"] == row["day_frame_id"] == "day_ref1"
    assert np.isfinite(row["homography"]).all() and np.isnan(orb.at[0, "homography"]).all()
