"""The comparisons fixed in advance (``evaluation.statistics.planned_comparisons``): each night
input against ``night as is`` and against ``night → clahe`` on the same features, and every other
feature configuration against ``sift`` on the same input; the count the README reports."""

from __future__ import annotations

import itertools

import pandas as pd

from night_pipeline.evaluation.statistics import comparison_count, planned_comparisons

NIGHT_INPUTS = ["night as is", "night → clahe", "night → gamma_clahe", "night as is, sift_dark"]


def _keys(features=("sift", "aliked_lightglue"), retrievals=("gps_prior", "oracle")) -> pd.DataFrame:
    rows = [("day_2", r, f, "day as is") for f, r in itertools.product(features, retrievals)]
    rows += [("night_1", r, f, i) for f, r, i in itertools.product(features, retrievals, NIGHT_INPUTS)]
    keys = pd.DataFrame(rows, columns=["traversal", "retrieval", "features", "input"])
    return pd.concat([keys, keys.iloc[::3]], ignore_index=True)  # repeated rows, as per-frame tables


def test_every_input_against_both_references_and_every_configuration_against_sift():
    planned = planned_comparisons(_keys())
    one = planned[(planned["retrieval"] == "oracle") & (planned["features"] == "sift")]
    assert sorted(map(tuple, one.loc[one["kind"] == "input", ["input", "reference_input"]].to_numpy())) == [
        ("night as is, sift_dark", "night as is"),
        ("night as is, sift_dark", "night → clahe"),
        ("night → clahe", "night as is"),  # not also its mirror
        ("night → gamma_clahe", "night as is"),
        ("night → gamma_clahe", "night → clahe"),
    ]
    learned = planned[(planned["kind"] == "features") & (planned["retrieval"] == "oracle")]
    assert set(learned["input"]) == set(NIGHT_INPUTS)
    assert (learned["features"] == "aliked_lightglue").all() and (
        learned["reference_features"] == "sift"
    ).all()
    assert (learned["input"] == learned["reference_input"]).all()
    assert "day_2" not in set(planned["traversal"])  # the day control is compared with nothing
    # 2 retrievals x (2 features x 5 input comparisons + 4 inputs against sift)
    assert comparison_count(planned) == {"comparisons": 28, "input_comparisons": 20, "feature_comparisons": 8}


def test_the_list_follows_the_configuration_only():
    """A missing reference gives no comparison; one feature configuration, no feature comparison;
    a protocol column is one more stratum."""
    keys = _keys(features=("sift",), retrievals=("global",))
    no_clahe = keys[keys["input"] != "night → clahe"]
    planned = planned_comparisons(no_clahe)
    assert set(planned["reference_input"]) == {"night as is"} and len(planned) == 2
    assert comparison_count(planned_comparisons(keys))["feature_comparisons"] == 0
    both = pd.concat([keys.assign(protocol="unseen_places"), keys.assign(protocol="known_map")])
    assert comparison_count(planned_comparisons(both))["comparisons"] == 2 * 5
    assert list(planned_comparisons(keys.drop(columns="features")).columns) == [
        "traversal",
        "retrieval",
        "kind",
        "features",
        "input",
        "reference_features",
        "reference_input",
    ]
