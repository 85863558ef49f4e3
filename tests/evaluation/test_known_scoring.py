"""Known answers for the matching table and its verdict (``evaluation.scoring``), the level where
the README's "CLAHE 6.43 against the proposed method's 3.19, paired -3.24 [-4.95, -1.90]" and
``paired_interval_clear_of_zero`` are computed, and for the chance floor's choice of patch.

The scores are constructed: three signs whose proposed-minus-CLAHE differences are very different
(+12, +1, -3), so the interval resampled by sign reaches below zero while one resampled by patch
would not; every expected number is recomputed here from the rows by hand.
"""

from __future__ import annotations

import cv2
import numpy as np
import pandas as pd
import pytest
from tests.support import EVALUATION_PARAMS, hand_bootstrap_t

from night_pipeline.evaluation.matching import count_feature_matches, detect, make_orb
from night_pipeline.evaluation.scoring import TABLE_METRICS, score_patches, summarise_patch_scores

PARAMS = {
    "seed": 3,
    "proposed_method": "patch_pix2pix",
    "method_order": ["night_input", "clahe", "patch_pix2pix"],
    "bootstrap_samples": 1000,
    "orb": EVALUATION_PARAMS["orb"],
    "tolerance_px": 3.0,
    "ransac_threshold_px": 3.0,
}
SIGN_OF_PATCH = {f"p{i}": s for i, s in enumerate(["A"] * 6 + ["B"] * 6 + ["C"] * 6)}
CLAHE = {"A": 5.0, "B": 8.0, "C": 9.0}
PROPOSED_MINUS_CLAHE = {"A": 12.0, "B": 1.0, "C": -3.0}
METRICS = TABLE_METRICS


def _scores() -> pd.DataFrame:
    rows = []
    wobble = dict(zip(SIGN_OF_PATCH, np.tile([0.5, -0.5, 0.0], 6), strict=True))  # sign means kept
    for method in ["patch_pix2pix", "night_input", "clahe"]:
        for pid, sign in SIGN_OF_PATCH.items():
            clahe = CLAHE[sign] + wobble[pid]
            aligned = {
                "clahe": clahe,
                "patch_pix2pix": clahe + PROPOSED_MINUS_CLAHE[sign],
                "night_input": 1.0,
            }[method]
            rows.append(
                {
                    "patch_id": pid,
                    "object_id": sign,
                    "true_object": sign != "C",
                    "method": method,
                    **dict.fromkeys(METRICS, 0.5),
                    "aligned_matches": aligned,
                    "chance_aligned_matches": 0.25 if method != "night_input" else 0.0,
                }
            )
    scores = pd.DataFrame(rows)
    return scores.sample(frac=1.0, random_state=1).reset_index(drop=True)  # pairing must go by patch id


def _by_sign_interval(values, signs, n_boot, seed, level=0.95):
    labels = sorted(set(signs))
    members = [np.asarray(values)[np.asarray(signs) == s] for s in labels]
    picks = np.random.default_rng(seed).integers(0, len(labels), size=(n_boot, len(labels)))
    means = [np.concatenate([members[p] for p in row]).mean() for row in picks]
    return np.quantile(means, [(1 - level) / 2, (1 + level) / 2])


def _per_patch_interval(values, n_boot, seed, level=0.95):
    picks = np.random.default_rng(seed).integers(0, len(values), size=(n_boot, len(values)))
    return np.quantile(np.asarray(values)[picks].mean(1), [(1 - level) / 2, (1 + level) / 2])


def test_the_tables_paired_interval_is_the_hand_resampled_one_by_sign():
    scores = _scores()
    table, md, verdict = summarise_patch_scores(scores, PARAMS)
    row = table.set_index("method").loc["clahe"]
    by_patch = scores.pivot(index="patch_id", columns="method", values="aligned_matches")
    diff = (by_patch["patch_pix2pix"] - by_patch["clahe"]).sort_index()
    signs = [SIGN_OF_PATCH[p] for p in diff.index]
    assert diff.groupby(signs).mean().to_dict() == pytest.approx(PROPOSED_MINUS_CLAHE)
    assert row["proposed_minus_this_mean_difference"] == pytest.approx(10.0 / 3)
    assert row["proposed_minus_this_groups"] == 3
    lo, hi = hand_bootstrap_t(diff.to_numpy(), signs, PARAMS["bootstrap_samples"], PARAMS["seed"])
    assert (row["proposed_minus_this_ci_low"], row["proposed_minus_this_ci_high"]) == pytest.approx((lo, hi))
    assert lo < 0 < hi
    # the bug this guards against: resampling patches as if independent is clear of zero here
    p_lo, p_hi = _per_patch_interval(diff.to_numpy(), PARAMS["bootstrap_samples"], PARAMS["seed"])
    assert p_lo > 0 and (hi - lo) > 2 * (p_hi - p_lo)
    # three sign means +12, +1, -3: the negative has rank 2; 3 of the 8 sign patterns have W <= 2
    assert row["proposed_minus_this_wilcoxon_p"] == pytest.approx(2 * 3 / 8)
    # the verdict says it plainly, about the best other method (CLAHE, not the night input)
    assert verdict["best_other_method"] == "clahe"
    assert verdict["proposed_minus_best_other"] == pytest.approx(
        {"mean": 10.0 / 3, "ci_low": lo, "ci_high": hi}
    )
    assert verdict["paired_interval_clear_of_zero"] is False
    assert f"{10 / 3:+.1f} [{lo:+.1f}, {hi:+.1f}], p=0.75 |" in md


def test_the_verdicts_booleans_on_known_means():
    scores = _scores()
    _, md, verdict = summarise_patch_scores(scores, PARAMS)
    proposed = scores[scores["method"] == "patch_pix2pix"]
    assert verdict["proposed_verified_mean"] == pytest.approx(proposed["aligned_matches"].mean())
    assert verdict["proposed_verified_mean"] == pytest.approx((17 + 9 + 6) / 3)
    assert verdict["best_other_verified_mean"] == pytest.approx((5 + 8 + 9) / 3)
    assert verdict["proposed_beats_every_other_method"] is True
    assert "The proposed method has the highest mean verified count." in md
    # the night input counts 1 everywhere and the chance floor 0.25: both below the proposed
    # method's lowest resample (every sign C: 6)
    assert verdict["interval_clear_of_night_input"] is True
    assert verdict["interval_clear_of_chance_floor"] is True
    # a proposed method whose sign C counts fall to the floor: the interval is no longer clear of it
    floor = scores.copy()
    low = (floor["method"] == "patch_pix2pix") & (floor["object_id"] == "C")
    floor.loc[low, "aligned_matches"] = 0.1
    floor.loc[floor["method"] == "patch_pix2pix", "chance_aligned_matches"] = 0.3
    v = summarise_patch_scores(floor, PARAMS)[2]
    assert v["interval_clear_of_chance_floor"] is False and v["interval_clear_of_night_input"] is False


def test_a_clear_paired_interval_is_said_clear():
    scores = _scores()
    ahead = scores.copy()
    proposed = ahead["method"] == "patch_pix2pix"
    ahead.loc[proposed & (ahead["object_id"] == "C"), "aligned_matches"] += 5.0  # C: +2 now
    v = summarise_patch_scores(ahead, PARAMS)[2]
    assert v["proposed_minus_best_other"]["ci_low"] == pytest.approx(1.0, abs=0.5)  # sign B's +1
    assert v["paired_interval_clear_of_zero"] is True
    behind = scores.replace({"method": {"patch_pix2pix": "clahe", "clahe": "patch_pix2pix"}})
    v = summarise_patch_scores(behind, PARAMS)[2]
    assert v["proposed_minus_best_other"]["mean"] == pytest.approx(-10.0 / 3)
    assert v["paired_interval_clear_of_zero"] is False  # the same interval, mirrored


# ---- the chance floor: the day patch of another *sign*, of the test set where it has two signs


def _texture(seed, size=64):
    rng = np.random.default_rng(seed)
    img = np.full((size, size), 90, np.uint8)
    for _ in range(14):
        c = tuple(int(v) for v in rng.integers(0, size, 2))
        cv2.circle(img, c, int(rng.integers(2, 7)), int(rng.integers(0, 255)), -1)
    return img


def _patches(test_signs, train_signs=("T",)):
    """Day patches identical within a sign, unrelated across signs: a chance patch of the same sign
    would match as well as the truth."""
    rows, pairs, converted = [], {}, {}
    signs = [(s, "test") for s in test_signs] + [(s, "train") for s in train_signs]
    for k, (sign, split) in enumerate(signs):
        day = _texture(ord(sign[0]))
        pid = f"{split}{k}"
        pairs[pid] = np.hstack([day // 5, day])
        rows.append({"patch_id": pid, "object_id": sign, "split": split, "true_object": k % 2 == 0})
        if split == "test":
            converted[f"patch_pix2pix/{pid}"] = day  # a perfect conversion
    return pd.DataFrame(rows), pairs, converted


def test_the_chance_floor_takes_another_test_signs_day_patch():
    patches, pairs, converted = _patches(["A", "A", "B", "A", "C", "B"])
    scores = score_patches(converted, pairs, patches, {**PARAMS, "orb": PARAMS["orb"]})
    sign = patches.set_index("patch_id")["object_id"]
    test = patches[patches["split"] == "test"]
    # each row carries its patch's true_object flag (the table's 'true signs' column reads it)
    truth = patches.set_index("patch_id")["true_object"]
    assert scores["true_object"].tolist() == truth[scores["patch_id"]].tolist()
    assert not scores["true_object"].all()
    for row in scores.itertuples():
        assert sign[row.chance_patch_id] != row.object_id
        assert row.chance_patch_id in set(test["patch_id"])
    # drawn uniformly from the other signs' test patches with the evaluation seed, in patch order
    rng = np.random.default_rng(PARAMS["seed"])
    others = [test.loc[test["object_id"] != s, "patch_id"].to_numpy() for s in test["object_id"]]
    expected = [o[rng.integers(len(o))] for o in others]
    chosen = scores.drop_duplicates("patch_id").set_index("patch_id").loc[test["patch_id"], "chance_patch_id"]
    assert chosen.tolist() == expected
    # and the chance counts are the counts against that patch's day half
    orb = make_orb(PARAMS["orb"])
    perfect = scores[scores["method"] == "patch_pix2pix"].set_index("patch_id")
    for pid, row in perfect.iterrows():
        query, chance_day = converted[f"patch_pix2pix/{pid}"], pairs[row["chance_patch_id"]][:, 64:]
        c = count_feature_matches(detect(query, orb), detect(chance_day, orb), 3.0, 3.0)
        assert (row["chance_aligned_matches"], row["chance_thesis_matches"]) == (
            c.aligned_matches,
            c.thesis_matches,
        )
        assert row["chance_aligned_matches"] < 0.2 * row["aligned_matches"]


def test_with_one_test_sign_the_chance_floor_takes_another_signs_patch_of_any_split():
    patches, pairs, converted = _patches(["A", "A"], train_signs=("T", "A"))
    scores = score_patches(converted, pairs, patches, PARAMS)
    assert set(scores["chance_patch_id"]) == {"train2"}  # the only patch of another sign
    with pytest.raises(ValueError, match="at least two distinct signs"):
        only_a = patches[patches["object_id"] == "A"]
        score_patches(converted, pairs, only_a, PARAMS)


def test_evaluation_workers_reach_the_patch_scorers_pool(monkeypatch):
    """``evaluation.workers`` is the worker count ``score_patches``' ``ordered_map`` gets (a spy
    delegating to the serial map, so no process is started); 1 when it is not set."""
    from night_pipeline.evaluation import scoring

    real, seen = scoring.ordered_map, []

    def spy(fn, items, *, workers=1, **kw):
        seen.append(workers)
        return real(fn, items, workers=1, **kw)

    monkeypatch.setattr(scoring, "ordered_map", spy)
    patches, pairs, converted = _patches(["A", "B"])
    for workers in (3, None):
        extra = {} if workers is None else {"workers": workers}
        scoring.score_patches(converted, pairs, patches, {**PARAMS, **extra})
    assert seen == [3, 1]
