"""Known answers for the matching tables, the verdict and the frame scores (evaluation.scoring):
every interval is the one the profile's bootstrap gives by hand, the verdict's booleans at their
boundaries (ties, an interval touching zero), the thresholds reach every count, the frame's crop
and border are the warped day frame's, and the Markdown says what the numbers say."""

from __future__ import annotations

import cv2
import numpy as np
import pandas as pd
import pytest

from night_pipeline.evaluation.matching import (
    count_feature_matches,
    count_local_matches,
    count_matches,
    detect,
    image_quality,
    keep_inside,
    make_orb,
)
from night_pipeline.evaluation.scoring import (
    NIGHT_INPUT,
    TABLE_METRICS,
    _local_frame_scores,
    _local_patch_scores,
    _scores,
    feature_confs,
    score_frames,
    summarise_frame_scores,
    summarise_patch_scores,
    verdict,
    warped_area,
)
from night_pipeline.evaluation.statistics import Resampling, grouped_bootstrap_ci, paired_comparison
from night_pipeline.mapping.features import extract, resolve_conf
from night_pipeline.stages import StageSkipped

METRICS = TABLE_METRICS
SIFT = [
    "sift_ransac_inliers",
    "sift_aligned_matches",
    "sift_matches",
    "sift_keypoints_query",
    "sift_chance_ransac_inliers",
    "sift_chance_aligned_matches",
]
PARAMS = {
    "seed": 11,
    "bootstrap_samples": 37,
    "proposed_method": "patch_pix2pix",
    "method_order": ["night_input", "clahe", "patch_pix2pix"],
    "thesis_reported": {"clahe": 7.5},
}


def _patch_scores(true_object=True) -> pd.DataFrame:
    rng = np.random.default_rng(2)
    rows = []
    for method in ("night_input", "patch_pix2pix", "clahe"):
        for i in range(12):
            rows.append(
                {
                    "patch_id": f"p{i}",
                    "object_id": f"S{i % 4}",
                    "true_object": bool(true_object and i % 3),
                    "method": method,
                    **{m: float(rng.integers(0, 30)) for m in METRICS + SIFT},
                }
            )
    return pd.DataFrame(rows).sample(frac=1.0, random_state=0).reset_index(drop=True)


def test_every_interval_of_the_patch_table_is_the_profiles_bootstrap_by_sign():
    """Not the library's default bootstrap (2,000 resamples, seed 0): the profile's 37 and 11."""
    scores = _patch_scores()
    table, _, _ = summarise_patch_scores(scores, PARAMS)
    resampling = Resampling(37, seed=11)
    assert table["method"].tolist() == ["night_input", "clahe", "patch_pix2pix"]
    for _, row in table.iterrows():
        s = scores[scores["method"] == row["method"]]
        assert (row["patches"], row["signs"], row["true_object_patches"]) == (12, 4, 8)
        for m in METRICS + SIFT:
            assert (row[m], row[f"{m}_ci_low"], row[f"{m}_ci_high"]) == pytest.approx(
                grouped_bootstrap_ci(s[m], s["object_id"], resampling), nan_ok=True
            ), (row["method"], m)
        true = s[s["true_object"]]
        hand = grouped_bootstrap_ci(true["aligned_matches"], true["object_id"], resampling)
        assert (
            row["true_object_aligned_matches"],
            row["true_object_aligned_matches_ci_low"],
            row["true_object_aligned_matches_ci_high"],
        ) == pytest.approx(hand)
    base = scores[scores["method"] == "patch_pix2pix"].set_index("patch_id")
    other = scores[scores["method"] == "clahe"].set_index("patch_id").loc[base.index]
    hand = paired_comparison(base["aligned_matches"], other["aligned_matches"], base["object_id"], resampling)
    clahe = table.set_index("method").loc["clahe"]
    assert {k: clahe[f"proposed_minus_this_{k}"] for k in hand} == pytest.approx(hand)
    assert clahe["thesis_reported_matches"] == 7.5


def test_without_true_signs_or_the_proposed_method_the_table_says_nothing_of_them():
    table, _, _ = summarise_patch_scores(_patch_scores(true_object=False), PARAMS)
    assert (table["true_object_patches"] == 0).all() and table["true_object_aligned_matches"].isna().all()
    without = _patch_scores()
    without = without[without["method"] != "patch_pix2pix"]
    table, md, v = summarise_patch_scores(without, PARAMS)
    assert not [c for c in table.columns if c.startswith("proposed_minus_this")]
    assert v == {"proposed_method": "patch_pix2pix", "evaluated": False}
    assert md.startswith("# Patch matching (the thesis's Table 3, counted honestly)\n")


def _table(proposed=10.0, others=None, night=(1.0, 2.0), chance_high=3.0, paired=(-1.0, 2.0)):
    """A matching table by hand: the proposed method's mean and interval (8, 12), others' means."""
    rows = [
        {
            "method": "patch_pix2pix",
            "aligned_matches": proposed,
            "aligned_matches_ci_low": 8.0,
            "aligned_matches_ci_high": 12.0,
            "chance_aligned_matches_ci_high": chance_high,
        }
    ]
    if night is not None:
        rows.append(
            {
                "method": NIGHT_INPUT,
                "aligned_matches": 1.5,
                "aligned_matches_ci_low": night[0],
                "aligned_matches_ci_high": night[1],
            }
        )
    for name, mean in ({"clahe": 9.0} if others is None else others).items():
        rows.append(
            {
                "method": name,
                "aligned_matches": mean,
                "proposed_minus_this_mean_difference": 1.0,
                "proposed_minus_this_ci_low": paired[0],
                "proposed_minus_this_ci_high": paired[1],
            }
        )
    return pd.DataFrame(rows)


def test_the_verdict_at_its_boundaries():
    v = verdict(_table(), "patch_pix2pix")
    assert v == {
        "proposed_method": "patch_pix2pix",
        "evaluated": True,
        "proposed_verified_mean": 10.0,
        "best_other_method": "clahe",
        "best_other_verified_mean": 9.0,
        "proposed_beats_every_other_method": True,
        "interval_clear_of_night_input": True,
        "interval_clear_of_chance_floor": True,
        "proposed_minus_best_other": {"mean": 1.0, "ci_low": -1.0, "ci_high": 2.0},
        "paired_interval_clear_of_zero": False,
    }
    assert (
        verdict(_table(others={"clahe": 10.0}), "patch_pix2pix")["proposed_beats_every_other_method"] is False
    )
    assert (
        verdict(_table(others={"clahe": 11.0}), "patch_pix2pix")["proposed_beats_every_other_method"] is False
    )
    touching = verdict(_table(night=(1.0, 8.0), chance_high=8.0), "patch_pix2pix")  # a low of 8 touches 8
    assert (
        touching["interval_clear_of_night_input"] is False
        and touching["interval_clear_of_chance_floor"] is False
    )
    for (low, high), clear in (
        ((0.0, 2.0), False),
        ((-2.0, 0.0), False),
        ((0.5, 2.0), True),
        ((-2.0, -0.5), True),
        ((-1.0, 0.5), False),
    ):
        assert verdict(_table(paired=(low, high)), "patch_pix2pix")["paired_interval_clear_of_zero"] is clear
    assert "paired_interval_clear_of_zero" not in verdict(_table(paired=(np.nan, np.nan)), "patch_pix2pix")
    alone = verdict(_table(others={}, night=None), "patch_pix2pix")
    assert alone["best_other_method"] is None and alone["best_other_verified_mean"] is None
    assert (
        alone["proposed_beats_every_other_method"] is True and alone["interval_clear_of_night_input"] is False
    )
    assert "paired_interval_clear_of_zero" not in alone


def _summary_scores(proposed: float, clahe: float) -> pd.DataFrame:
    scores = _patch_scores()
    scores.loc[scores["method"] == "patch_pix2pix", "aligned_matches"] = proposed
    scores.loc[scores["method"] == "clahe", "aligned_matches"] = clahe
    scores.loc[scores["method"] == NIGHT_INPUT, "aligned_matches"] = 1.0
    return scores


def test_the_tables_closing_sentence_says_who_wins_or_that_they_tie():
    md = summarise_patch_scores(_summary_scores(6.0, 6.0), PARAMS)[1]
    assert md.startswith("# Patch matching") and "| clahe | 12 |" in md, "the sentence follows the table"
    assert md.endswith("\nNo method wins: the proposed method ties with clahe at 6.0 verified matches.\n")
    md = summarise_patch_scores(_summary_scores(5.0, 7.0), PARAMS)[1]
    assert md.startswith("# Patch matching") and "| clahe | 12 |" in md, "the sentence follows the table"
    assert md.endswith(
        "\n**A baseline wins**: clahe has a higher mean verified count (7.0) than the "
        "proposed method (5.0).\n"
    )
    md = summarise_patch_scores(_summary_scores(30.0, 7.0), PARAMS)[1]
    assert md.endswith("\nThe proposed method has the highest mean verified count.\n")


def test_feature_confs_names_a_bad_list():
    with pytest.raises(ValueError, match="must be a list of feature configuration names, got 5"):
        feature_confs({"features": 5}, "patches")
    with pytest.raises(ValueError, match="the thesis's ORB counts are always scored and listed first$"):
        feature_confs({"features": ["sift"]}, "patches")
    with pytest.raises(ValueError) as twice:
        feature_confs({"features": ["orb", "orb"]}, "patches")
    assert str(twice.value).endswith("]") and "unknown" not in str(twice.value)
    assert feature_confs(
        {"features": ["orb", "sift"], "feature_overrides": {"frames": {"max_keypoints": 9}}}, "frames"
    ) == {"sift": resolve_conf({"base": "sift", "max_keypoints": 9})}


# ---- the counts reach their thresholds


def _orb_image(seed=1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur(
        np.kron(rng.integers(0, 256, (16, 16)), np.ones((8, 8))).astype(np.uint8), (3, 3), 0
    )


def _displaced(query: np.ndarray) -> np.ndarray:
    """The query shifted by (3, 2), one band pasted 3.6 px off that shift."""
    out = np.zeros_like(query)
    out[2:, 3:] = query[:-2, :-3]
    out[64:100, 26:86] = query[60:96, 20:80]
    return out


THRESHOLDS = {"tolerance_px": 0.5, "ransac_threshold_px": 4.0}  # neither is matching's default


def test_the_patch_counts_use_the_profiles_tolerance_and_threshold():
    orbs = {
        "tuned": make_orb({"nlevels": 1, "edgeThreshold": 15, "patchSize": 15, "fastThreshold": 10}),
        "default": make_orb({"nlevels": 2, "edgeThreshold": 15, "patchSize": 15}),
    }
    query, day, chance = _orb_image(), _displaced(_orb_image()), _orb_image(7)
    day_f = {name: detect(day, orb) for name, orb in orbs.items()}
    got = _scores(query, day_f, {"tuned": detect(chance, orbs["tuned"])}, orbs, THRESHOLDS)
    c = count_feature_matches(detect(query, orbs["tuned"]), day_f["tuned"], 0.5, 4.0)
    d = count_feature_matches(detect(query, orbs["default"]), day_f["default"], 0.5, 4.0)
    f = count_feature_matches(detect(query, orbs["tuned"]), detect(chance, orbs["tuned"]), 0.5, 4.0)
    assert got == {
        "keypoints_query": c.keypoints_query,
        "keypoints_day": c.keypoints_reference,
        "thesis_matches": c.thesis_matches,
        "aligned_matches": c.aligned_matches,
        "ransac_inliers": c.ransac_inliers,
        "default_orb_thesis_matches": d.thesis_matches,
        "default_orb_aligned_matches": d.aligned_matches,
        "chance_thesis_matches": f.thesis_matches,
        "chance_aligned_matches": f.aligned_matches,
        "chance_ransac_inliers": f.ransac_inliers,
    }
    at_defaults = count_feature_matches(detect(query, orbs["tuned"]), day_f["tuned"], 3.0, 3.0)
    assert (c.aligned_matches, c.ransac_inliers) != (at_defaults.aligned_matches, at_defaults.ransac_inliers)
    assert c.ransac_inliers > at_defaults.ransac_inliers

    conf = resolve_conf("sift")
    # the chance floor's patch: the displaced one again, so its counts move with the thresholds too
    sift_day, sift_chance = {"sift": extract(day, conf)}, {"sift": extract(_displaced(_orb_image()), conf)}
    local = _local_patch_scores(query, {"sift": conf}, sift_day, sift_chance, THRESHOLDS)
    fq = extract(query, conf)
    own = count_local_matches(fq, sift_day["sift"], conf, 0.5, 4.0)
    floor = count_local_matches(fq, sift_chance["sift"], conf, 0.5, 4.0)
    assert local == {
        "sift_ransac_inliers": own.ransac_inliers,
        "sift_aligned_matches": own.aligned_matches,
        "sift_matches": own.thesis_matches,
        "sift_keypoints_query": own.keypoints_query,
        "sift_chance_ransac_inliers": floor.ransac_inliers,
        "sift_chance_aligned_matches": floor.aligned_matches,
    }
    for side in (sift_day, sift_chance):  # the tolerance and the threshold each move the counts
        at_3 = count_local_matches(fq, side["sift"], conf, 0.5, 3.0)
        assert at_3.ransac_inliers != count_local_matches(fq, side["sift"], conf, 0.5, 4.0).ransac_inliers
    wide = count_local_matches(fq, sift_day["sift"], conf, 4.0, 4.0)
    assert wide.aligned_matches > own.aligned_matches, "the tolerance reaches the learned counts"
    inside = np.ones(query.shape, bool)
    frame = _local_frame_scores(
        query, {"sift": conf}, sift_day, inside, {"frame_tolerance_px": 0.5, "ransac_threshold_px": 4.0}
    )
    assert frame == {
        k: local[k]
        for k in ("sift_ransac_inliers", "sift_aligned_matches", "sift_matches", "sift_keypoints_query")
    }
    strict = count_local_matches(fq, sift_day["sift"], conf, 0.5, 1.0)
    assert strict.ransac_inliers != own.ransac_inliers, "the threshold reaches the learned counts"


# ---- whole frames


FRAME_PARAMS = {
    "frame_orb": {"nlevels": 1, "edgeThreshold": 15, "patchSize": 15, "fastThreshold": 10},
    "frame_tolerance_px": 4.0,  # neither is matching's default (3 px)
    "ransac_threshold_px": 4.0,
    "frame_feature_border_px": 8,
    "features": ["orb", "sift"],
    "seed": 3,
    "bootstrap_samples": 37,
}


def test_the_warped_area_its_crop_and_its_border():
    """A 200 x 136 (w x h) frame and a day frame shifted by (6, 4), then by (-6, -4): the area the
    warp covers, its bounding box, and the area 8 px away from the blank band (the image's own
    edges are not eroded)."""
    for (dx, dy), rows, cols in (
        ((6, 4), slice(4, 136), slice(6, 200)),
        ((-6, -4), slice(0, 132), slice(0, 194)),
    ):
        h = np.array([[1.0, 0, dx], [0, 1.0, dy], [0, 0, 1]])
        valid, crop, inside = warped_area(h, (136, 200), (136, 200), 8)
        expected = np.zeros((136, 200), bool)
        expected[rows, cols] = True
        np.testing.assert_array_equal(valid, expected)
        assert crop == (rows, cols)
        eroded = np.zeros_like(expected)
        eroded[
            slice(rows.start + 8 * (dy > 0), rows.stop - 8 * (dy < 0)),
            slice(cols.start + 8 * (dx > 0), cols.stop - 8 * (dx < 0)),
        ] = True
        np.testing.assert_array_equal(inside, eroded)
        np.testing.assert_array_equal(warped_area(h, (136, 200), (136, 200), 0)[2], expected)
    small = warped_area(np.eye(3), (100, 150), (136, 200), 1)  # a smaller day frame covers less
    assert small[1] == (slice(0, 100), slice(0, 150)) and small[2].sum() == 99 * 149


def _frame_case(tmp_path, dx=6, dy=4):
    """A 200 x 136 (w x h) day frame in colour, the night frame the same scene shifted by
    (dx, dy) with one band pasted again 3.6 px off that shift (its matches verified within 4 px,
    homography inliers at 4 px, neither at 3): the pair's homography maps day pixels onto the
    night frame, so the warp leaves a band of |dx| columns and |dy| rows blank."""
    rng = np.random.default_rng(5)
    blocks = np.kron(rng.integers(0, 256, (17, 25)), np.ones((8, 8))).astype(np.uint8)
    scene = cv2.GaussianBlur(blocks, (3, 3), 0)
    day = scene[:136, :200]
    h = np.array([[1.0, 0, dx], [0, 1.0, dy], [0, 0, 1]])
    night = cv2.warpPerspective(day, h, (200, 136))
    night[60:96, 80:140] = cv2.warpPerspective(day, h, (200, 136))[57:93, 77:137]  # (3, 3) off: 4.2 px
    night[60:96, 20:70] = cv2.warpPerspective(day, h, (200, 136))[58:94, 17:67]  # (3, 2) off: 3.6 px
    cv2.imwrite(str(tmp_path / "day.png"), cv2.cvtColor(day, cv2.COLOR_GRAY2BGR))
    cv2.imwrite(str(tmp_path / "night.png"), cv2.cvtColor((night // 4).astype(np.uint8), cv2.COLOR_GRAY2BGR))
    index = pd.DataFrame(
        {"frame_id": ["n1", "d1", "n2", "n3"], "path": ["night.png", "day.png", "night.png", "night.png"]}
    )
    pairs = pd.DataFrame(
        {
            "night_frame_id": ["n1", "n2", "n3"],
            "day_frame_id": ["d1", "d1", "d1"],
            "status": ["verified", "unverified", "unverified"],
            "homography": [h.ravel().tolist()] * 3,
        }
    )
    return day, night, h, index, pairs


@pytest.mark.parametrize("shift", [(6, 4), (-6, -4)])
def test_a_frame_is_scored_on_the_warped_day_frame_inside_its_valid_area(tmp_path, shift):
    day, night, h, index, pairs = _frame_case(tmp_path, *shift)
    converted = {"same/n1": night, "same/n2": night}  # n2 has no verified pair: never scored
    params = {**FRAME_PARAMS, "raw_root": str(tmp_path)}
    rows = score_frames(converted, pairs, index, params).set_index("method")
    assert rows["frame_id"].tolist() == ["n1", "n1"] and rows.index.tolist() == [NIGHT_INPUT, "same"]
    aligned = cv2.warpPerspective(day, h, (200, 136))
    valid, crop, inside = warped_area(h, (136, 200), (136, 200), 8)
    orb = make_orb(params["frame_orb"])
    conf = resolve_conf("sift")
    day_sift = keep_inside(extract(aligned, conf), inside)
    for method, query in ((NIGHT_INPUT, night // 4), ("same", night)):
        q = np.where(valid, query, 0).astype(np.uint8)
        c = count_matches(q, aligned, orb, tolerance_px=4.0, ransac_threshold_px=4.0)
        r = rows.loc[method]
        got = (r["keypoints_query"], r["thesis_matches"], r["aligned_matches"], r["ransac_inliers"])
        assert got == (c.keypoints_query, c.thesis_matches, c.aligned_matches, c.ransac_inliers), method
        at_3 = count_matches(q, aligned, orb)
        assert (c.aligned_matches, c.ransac_inliers) != (at_3.aligned_matches, at_3.ransac_inliers)
        quality = image_quality(q[crop], aligned[crop])
        assert (r["ssim"], r["psnr"], r["mae"]) == pytest.approx(tuple(quality.values())), method
        sift = count_local_matches(keep_inside(extract(q, conf), inside), day_sift, conf, 4.0, 4.0)
        assert (r["sift_ransac_inliers"], r["sift_aligned_matches"], r["sift_matches"]) == (
            sift.ransac_inliers,
            sift.aligned_matches,
            sift.thesis_matches,
        ), method
    assert rows.loc["same", "aligned_matches"] > 100


def test_frames_without_a_verified_pair_leave_frame_matching_out_saying_how_many_were(tmp_path):
    _, night, _, index, pairs = _frame_case(tmp_path)
    params = {**FRAME_PARAMS, "raw_root": str(tmp_path)}
    with pytest.raises(StageSkipped) as skipped:
        score_frames({"same/n2": night}, pairs, index, params)
    assert skipped.value.gate == "frame_matching"
    assert skipped.value.reason == (
        "no converted night test frame with a verified day pair (1 of 3 night "
        "frames verified by pairing; see pairing_metrics.json)"
    )
    with pytest.raises(StageSkipped):
        score_frames({}, pairs, index, params)
    with pytest.raises(ValueError, match=r"converted_frames: key 'n1' is not '<method>/<frame_id>'"):
        score_frames({"n1": night}, pairs, index, params)


def test_the_frame_table_keeps_the_methods_order_and_the_profiles_bootstrap_by_frame():
    rng = np.random.default_rng(8)
    cols = [
        "aligned_matches",
        "ransac_inliers",
        "thesis_matches",
        "ssim",
        "psnr",
        "mae",
        "sift_ransac_inliers",
        "sift_aligned_matches",
        "sift_matches",
        "sift_keypoints_query",
    ]
    scores = pd.DataFrame(
        [
            {"frame_id": f"f{i}", "method": m, **{c: float(rng.integers(0, 50)) for c in cols}}
            for i in range(5)
            for m in ("night_input", "zeta", "clahe")
        ]
    )
    table = summarise_frame_scores(scores, FRAME_PARAMS)
    assert table["method"].tolist() == ["night_input", "zeta", "clahe"] and (table["frames"] == 5).all()
    resampling = Resampling(37, seed=3)
    for _, row in table.iterrows():
        s = scores[scores["method"] == row["method"]]
        for c in cols:
            assert (row[c], row[f"{c}_ci_low"], row[f"{c}_ci_high"]) == pytest.approx(
                grouped_bootstrap_ci(s[c], s["frame_id"], resampling)
            ), (row["method"], c)
    assert not [c for c in table.columns if "chance" in c]


GOLDEN_MD = """\
# Patch matching (the thesis's Table 3, counted honestly)

Means over test patches with 95 % bootstrap intervals resampled by physical sign. `verified` = \
matches within the tolerance of the same position (pairs are pixel-aligned); `thesis-style` = our \
reconstruction of the thesis's count (cross-checked brute-force ORB matches); `chance` = the same \
counts against the day patch of another sign; `true signs` = verified, over the patches of detections \
matched to a labelled sign (n of them).

| method | n | verified | verified, true signs (n) | RANSAC inliers | thesis-style | thesis reported \
| chance verified | chance thesis-style | keypoints | SSIM | PSNR (dB) | proposed − this (verified), p |
|---|---|---|---|---|---|---|---|---|---|---|---|---|
| night_input | 4 | 2.5 [2.1, 2.9] | 2.3 [2.0, 2.7] (3) | 3.0 [3.0, 3.0] | 4.0 [4.0, 4.0] |  \
| 7.0 [7.0, 7.0] | 8.0 [8.0, 8.0] | 5.0 | 0.100 [0.100, 0.100] | 10.0 | +10.0 [+10.0, +10.0], p=0.125 |
| clahe | 4 | 9.5 [9.1, 9.9] | 9.3 [9.0, 9.7] (3) | 10.0 [10.0, 10.0] | 11.0 [11.0, 11.0] | 7.5 \
| 14.0 [14.0, 14.0] | 15.0 [15.0, 15.0] | 12.0 | 0.450 [0.450, 0.450] | 17.0 | +3.0 [+3.0, +3.0], p=0.125 |
| patch_pix2pix (proposed) | 4 | 12.5 [12.1, 12.9] | 12.3 [12.0, 12.7] (3) | 13.0 [13.0, 13.0] \
| 14.0 [14.0, 14.0] |  | 17.0 [17.0, 17.0] | 18.0 [18.0, 18.0] | 15.0 | 0.600 [0.600, 0.600] | 20.0 |  |

## sift (beside the thesis's ORB)

The same patches matched with `sift`'s own extractor and matcher (`mapping.features`): `matcher` = \
its matches, `verified` and `RANSAC inliers` as above.

| method | RANSAC inliers | verified | matcher | chance RANSAC inliers | chance verified | keypoints |
|---|---|---|---|---|---|---|
| night_input | 12.0 [12.0, 12.0] | 13.0 [13.0, 13.0] | 14.0 [14.0, 14.0] | 16.0 [16.0, 16.0] \
| 17.0 [17.0, 17.0] | 15.0 |
| clahe | 19.0 [19.0, 19.0] | 20.0 [20.0, 20.0] | 21.0 [21.0, 21.0] | 23.0 [23.0, 23.0] \
| 24.0 [24.0, 24.0] | 22.0 |
| patch_pix2pix | 22.0 [22.0, 22.0] | 23.0 [23.0, 23.0] | 24.0 [24.0, 24.0] | 26.0 [26.0, 26.0] \
| 27.0 [27.0, 27.0] | 25.0 |

The proposed method has the highest mean verified count.
"""


def _golden_scores(true_object=lambda i: i < 3) -> pd.DataFrame:
    """Per method a base count ``v``; each column ``v`` plus its position (so a column read in the
    wrong place shows), SSIM ``v / 20``, verified ``v`` or ``v + 1`` alternating over 4 signs."""
    rows = []
    for method, v in {"night_input": 2.0, "clahe": 9.0, "patch_pix2pix": 12.0}.items():
        for i in range(4):
            row = {"patch_id": f"p{i}", "object_id": f"S{i}", "true_object": true_object(i), "method": method}
            row.update({k: v + j for j, k in enumerate(METRICS + SIFT)})
            row["ssim"], row["aligned_matches"] = v / 20, v + (i % 2)
            rows.append(row)
    return pd.DataFrame(rows)


def test_the_markdown_table_is_the_table_to_the_last_digit():
    """Checked by hand: night_input verified 2, 3, 2, 3 -> 2.5, over its three true signs 2.33;
    each further column its base plus its position; proposed - night input +10 at every sign
    (Wilcoxon over 4 signs, all positive: p = 2/16); CLAHE's reported 7.5 from the thesis."""
    params = {**PARAMS, "seed": 0, "bootstrap_samples": 20}
    md = summarise_patch_scores(_golden_scores(), params)[1]
    assert md == GOLDEN_MD
    none_true = summarise_patch_scores(_golden_scores(lambda i: False), params)[1]
    assert "| 4 | 2.5 [2.1, 2.9] | – (0) | 3.0 [3.0, 3.0] |" in none_true


def test_every_feature_configuration_gets_its_own_table():
    scores = _patch_scores()
    for col in SIFT:
        scores[col.replace("sift_", "aliked_nn_fast_")] = scores[col] + 1
    md = summarise_patch_scores(scores, PARAMS)[1]
    assert md.count("(beside the thesis's ORB)") == 2
    assert "## sift (beside the thesis's ORB)" in md and "## aliked_nn_fast (beside the thesis's ORB)" in md


def test_evaluation_workers_reach_the_frame_scorers_pool(tmp_path, monkeypatch):
    """``evaluation.workers`` is the worker count ``score_frames``' ``ordered_map`` gets (a spy
    delegating to the serial map, so no process is started); 1 when it is not set. The patch
    scorer's twin is in test_known_scoring.py."""
    from night_pipeline.evaluation import scoring

    real, seen = scoring.ordered_map, []

    def spy(fn, items, *, workers=1, **kw):
        seen.append(workers)
        return real(fn, items, workers=1, **kw)

    monkeypatch.setattr(scoring, "ordered_map", spy)
    _, night, _, index, pairs = _frame_case(tmp_path)
    frame_params = {**FRAME_PARAMS, "raw_root": str(tmp_path)}
    for workers in (3, None):
        extra = {} if workers is None else {"workers": workers}
        scoring.score_frames({"same/n1": night}, pairs, index, {**frame_params, **extra})
    assert seen == [3, 1]
