"""Node-level tests of the evaluation pipeline on constructed patches with known answers."""

from __future__ import annotations

import cv2
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from tests.support import EVALUATION_PARAMS as PARAMS

from night_pipeline.pipelines.evaluation.nodes import (
    plot_example_matches,
    plot_patch_grid,
    plot_verified_counts,
    score_frames,
    score_patches,
    summarise_frame_scores,
    summarise_patch_scores,
)


def _texture(seed, size=128):
    rng = np.random.default_rng(seed)
    img = np.full((size, size), 100, np.uint8)
    for _ in range(30):
        c = tuple(int(v) for v in rng.integers(0, size, 2))
        cv2.circle(img, c, int(rng.integers(3, 10)), int(rng.integers(0, 255)), -1)
    return img


@pytest.fixture(scope="module")
def data():
    pairs, rows, converted = {}, [], {}
    for k in range(6):
        day = _texture(k)
        night = (day // 6).astype(np.uint8)  # dark: few keypoints survive
        pid = f"p{k}"
        pair = np.hstack([night, day])
        pairs[pid] = lambda a=pair: a
        # sign_2 stands for a detection that matches no labelled sign
        rows.append({"patch_id": pid, "object_id": f"sign_{k // 2}", "split": "test", "true_object": k < 4})
        converted[f"patch_pix2pix/{pid}"] = lambda d=day: d  # a perfect conversion
        converted[f"clahe/{pid}"] = lambda n=night: cv2.createCLAHE(2.0, (8, 8)).apply(n)
    rows.append({"patch_id": "t0", "object_id": "sign_9", "split": "train", "true_object": True})
    patches = pd.DataFrame(rows)
    scores = score_patches(converted, pairs, patches, PARAMS)
    return pairs, patches, converted, scores


def test_every_test_patch_is_scored_for_every_method(data):
    _, _, _, scores = data
    assert len(scores) == 6 * 3 and set(scores["method"]) == {"night_input", "clahe", "patch_pix2pix"}
    perfect = scores[scores["method"] == "patch_pix2pix"]
    # cross-checking drops a few keypoints detected twice at one spot on two scales
    assert (perfect["aligned_matches"] >= 0.9 * perfect["keypoints_query"]).all()
    assert (perfect["aligned_matches"] == perfect["thesis_matches"]).all()
    assert (perfect["ssim"] > 0.99).all()
    # the chance floor is scored against another sign's day patch
    assert (scores["chance_patch_id"] != scores["patch_id"]).all()
    assert (perfect["chance_aligned_matches"] < 0.2 * perfect["aligned_matches"]).all()
    with pytest.raises(KeyError, match="no patch 'p5' for method 'clahe'"):
        score_patches({k: v for k, v in data[2].items() if k != "clahe/p5"}, data[0], data[1], PARAMS)


def test_no_test_patch_leaves_the_patch_scores_out_with_the_count(data):
    """conf/base_hard: pairing verified no night frame, so every patch pair is training or none;
    the stage is left out (the runner runs the map localization still), not failed."""
    from night_pipeline.stages import StageSkipped

    pairs, patches, converted, _ = data
    with pytest.raises(StageSkipped, match=rf"no test patch \({len(patches)} patch pair\(s\) cut") as skipped:
        score_patches(converted, pairs, patches.assign(split="train"), PARAMS)
    assert skipped.value.gate == "patch_matching"


def test_two_worker_processes_score_the_same_as_one(data):
    pairs, patches, converted, scores = data
    pd.testing.assert_frame_equal(score_patches(converted, pairs, patches, {**PARAMS, "workers": 2}), scores)


def test_the_table_has_a_row_per_method_with_grouped_intervals_and_a_verdict(data):
    _, _, _, scores = data
    table, md, verdict = summarise_patch_scores(scores, PARAMS)
    assert list(table["method"]) == ["night_input", "clahe", "patch_pix2pix"]
    assert (table["signs"] == 3).all()
    row = table.set_index("method").loc["patch_pix2pix"]
    assert row["aligned_matches_ci_low"] <= row["aligned_matches"] <= row["aligned_matches_ci_high"]
    assert row["thesis_reported_matches"] == 110.8
    night = table.set_index("method").loc["night_input"]
    assert night["proposed_minus_this_mean_difference"] > 0
    assert verdict["proposed_beats_every_other_method"] and verdict["interval_clear_of_chance_floor"]
    assert "| patch_pix2pix (proposed) |" in md and "110.8" in md
    # paired by sign against the best other method: the table's own difference row, said as a verdict
    best = table.set_index("method").loc[verdict["best_other_method"]]
    paired = verdict["proposed_minus_best_other"]
    assert (paired["mean"], paired["ci_low"], paired["ci_high"]) == (
        best["proposed_minus_this_mean_difference"],
        best["proposed_minus_this_ci_low"],
        best["proposed_minus_this_ci_high"],
    )
    assert verdict["paired_interval_clear_of_zero"] == (paired["ci_low"] > 0 or paired["ci_high"] < 0)


def test_the_table_reports_the_patches_of_true_signs_apart(data):
    _, _, _, scores = data
    assert scores.groupby("method")["true_object"].sum().eq(4).all()
    table, md, _ = summarise_patch_scores(scores, PARAMS)
    row = table.set_index("method").loc["clahe"]
    clahe = scores[scores["method"] == "clahe"]
    assert row["true_object_patches"] == 4
    expected = clahe.loc[clahe["true_object"], "aligned_matches"].mean()
    assert row["true_object_aligned_matches"] == pytest.approx(expected)
    assert f"{row['true_object_aligned_matches']:.1f} [" in md and "(4) |" in md


def test_a_baseline_that_wins_is_said_plainly(data):
    _, _, _, scores = data
    swapped = scores.replace({"method": {"patch_pix2pix": "clahe", "clahe": "patch_pix2pix"}})
    _, md, verdict = summarise_patch_scores(swapped, PARAMS)
    assert not verdict["proposed_beats_every_other_method"]
    assert "A baseline wins" in md and "clahe" in md
    assert verdict["proposed_minus_best_other"]["mean"] < 0


def test_whole_frames_are_compared_with_the_day_frame_warped_onto_them(tmp_path):
    day = _texture(11, 160)
    h = np.array([[1.0, 0, 4.0], [0, 1.0, -3.0], [0, 0, 1]])  # day -> night
    night = cv2.warpPerspective(day, h, (160, 160))
    cv2.imwrite(str(tmp_path / "d.png"), day)
    cv2.imwrite(str(tmp_path / "n.png"), night // 5)
    fi = pd.DataFrame({"frame_id": ["n", "d"], "path": ["n.png", "d.png"]})
    pairs = pd.DataFrame(
        [{"night_frame_id": "n", "day_frame_id": "d", "status": "verified", "homography": h.ravel().tolist()}]
    )
    converted = {"patch_pix2pix/n": lambda: night, "clahe/n": lambda: night // 5}
    scores = score_frames(converted, pairs, fi, {**PARAMS, "raw_root": str(tmp_path)})
    s = scores.set_index("method")
    assert s.loc["patch_pix2pix", "aligned_matches"] > 0.8 * s.loc["patch_pix2pix", "keypoints_query"]
    assert s.loc["patch_pix2pix", "aligned_matches"] > s.loc["night_input", "aligned_matches"]
    table = summarise_frame_scores(scores, PARAMS)
    assert set(table["method"]) == {"night_input", "patch_pix2pix", "clahe"}


def test_figures_are_drawn(data):
    pairs, _, converted, scores = data
    table, _, _ = summarise_patch_scores(scores, PARAMS)
    for fig in (
        plot_patch_grid(scores, converted, pairs, PARAMS),
        plot_verified_counts(table),
        plot_example_matches(scores, converted, pairs, PARAMS),
    ):
        assert isinstance(fig, plt.Figure) and fig.axes
        plt.close(fig)
    grid = plot_patch_grid(scores, converted, pairs, PARAMS)
    assert len(grid.axes) == 2 * 4  # night | clahe | proposed | day, two rows


# ALIKED + LightGlue beside the thesis's ORB, with fewer keypoints on the 128-px patches (cheap)
LEARNED = {
    **PARAMS,
    "features": ["orb", "aliked_lightglue"],
    "feature_overrides": {"patches": {"max_keypoints": 128}, "frames": {"max_keypoints": 256}},
}
ALIKED_COLUMNS = {
    f"aliked_lightglue_{c}"
    for c in [
        "ransac_inliers",
        "aligned_matches",
        "matches",
        "keypoints_query",
        "chance_ransac_inliers",
        "chance_aligned_matches",
    ]
}


@pytest.fixture(scope="module")
def learned_scores(data):
    pairs, patches, converted, _ = data
    return score_patches(converted, pairs, patches, LEARNED)


def test_learned_feature_counts_sit_beside_the_unchanged_orb_columns(data, learned_scores):
    _, _, _, scores = data
    assert set(learned_scores.columns) - set(scores.columns) == ALIKED_COLUMNS
    pd.testing.assert_frame_equal(learned_scores[list(scores.columns)], scores)  # ORB's figures stay
    s = learned_scores.set_index("method")
    perfect, night = s.loc["patch_pix2pix"], s.loc["night_input"]
    assert (perfect["aliked_lightglue_keypoints_query"] == 128).all()
    # a perfect conversion: (nearly) every learned keypoint matched in place; another sign's: ~none
    assert (perfect["aliked_lightglue_ransac_inliers"] >= 0.9 * 128).all()
    assert (perfect["aliked_lightglue_aligned_matches"] >= 0.9 * 128).all()
    assert (s["aliked_lightglue_chance_aligned_matches"] <= 3).all()
    assert (s["aliked_lightglue_chance_ransac_inliers"] <= 12).all()
    assert perfect["aliked_lightglue_ransac_inliers"].mean() > night["aliked_lightglue_ransac_inliers"].mean()


def test_two_worker_processes_score_learned_features_as_one(data, learned_scores):
    pairs, patches, converted, _ = data
    two = score_patches(converted, pairs, patches, {**LEARNED, "workers": 2})
    pd.testing.assert_frame_equal(two, learned_scores)


def test_the_table_gains_learned_columns_and_the_orb_table_and_verdict_stay(data, learned_scores):
    _, _, _, scores = data
    table, md, verdict = summarise_patch_scores(scores, PARAMS)
    ltable, lmd, lverdict = summarise_patch_scores(learned_scores, LEARNED)
    pd.testing.assert_frame_equal(ltable[list(table.columns)], table)
    assert lverdict == verdict and lmd.startswith(md.split("\n\nThe proposed")[0])
    added = set(ltable.columns) - set(table.columns)
    assert added == {f"{c}{end}" for c in ALIKED_COLUMNS for end in ["", "_ci_low", "_ci_high"]}
    row = ltable.set_index("method").loc["patch_pix2pix"]
    expected = learned_scores.loc[
        learned_scores["method"] == "patch_pix2pix", "aliked_lightglue_ransac_inliers"
    ]
    assert row["aliked_lightglue_ransac_inliers"] == pytest.approx(expected.mean())
    assert (
        row["aliked_lightglue_ransac_inliers_ci_low"]
        <= row["aliked_lightglue_ransac_inliers"]
        <= row["aliked_lightglue_ransac_inliers_ci_high"]
    )
    assert "## aliked_lightglue (beside the thesis's ORB)" in lmd and "## aliked_lightglue" not in md
    assert f"| patch_pix2pix | {row['aliked_lightglue_ransac_inliers']:.1f} [" in lmd


def test_whole_frames_gain_learned_counts_away_from_the_blanked_border(tmp_path):
    day = _texture(11, 160)
    h = np.array([[1.0, 0, 4.0], [0, 1.0, -3.0], [0, 0, 1]])  # day -> night
    night = cv2.warpPerspective(day, h, (160, 160))
    cv2.imwrite(str(tmp_path / "d.png"), day)
    cv2.imwrite(str(tmp_path / "n.png"), night // 5)
    fi = pd.DataFrame({"frame_id": ["n", "d"], "path": ["n.png", "d.png"]})
    pairs = pd.DataFrame(
        [{"night_frame_id": "n", "day_frame_id": "d", "status": "verified", "homography": h.ravel().tolist()}]
    )
    shuffled = np.random.default_rng(0).permutation(night.ravel()).reshape(night.shape)
    converted = {"patch_pix2pix/n": lambda: night, "clahe/n": lambda: shuffled}
    params = {**LEARNED, "raw_root": str(tmp_path)}
    orb_only = score_frames(converted, pairs, fi, {**PARAMS, "raw_root": str(tmp_path)})
    scores = score_frames(converted, pairs, fi, params)
    pd.testing.assert_frame_equal(scores[list(orb_only.columns)], orb_only)
    s = scores.set_index("method")
    perfect = s.loc["patch_pix2pix"]
    # the 8-px band beside the blanked border (3 rows, 4 columns here) holds no learned keypoint
    unfiltered = score_frames(converted, pairs, fi, {**params, "frame_feature_border_px": 0})
    kept = perfect["aliked_lightglue_keypoints_query"]
    assert (
        kept < unfiltered.set_index("method").loc["patch_pix2pix", "aliked_lightglue_keypoints_query"] <= 256
    )
    assert perfect["aliked_lightglue_ransac_inliers"] >= 0.9 * perfect["aliked_lightglue_keypoints_query"]
    assert s.loc["clahe", "aliked_lightglue_ransac_inliers"] <= 10  # pixels shuffled: chance
    assert (
        s.loc["night_input", "aliked_lightglue_ransac_inliers"]
        > s.loc["clahe", "aliked_lightglue_ransac_inliers"]
    )
    table = summarise_frame_scores(scores, params)
    assert {"aliked_lightglue_ransac_inliers_ci_low", "aliked_lightglue_matches"} <= set(table.columns)
    assert not any("chance" in c for c in table.columns)
    pd.testing.assert_frame_equal(
        table[list(summarise_frame_scores(orb_only, PARAMS).columns)],
        summarise_frame_scores(orb_only, PARAMS),
    )
