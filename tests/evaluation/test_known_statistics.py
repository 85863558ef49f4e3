"""Known answers for the statistics behind every verdict (``evaluation.statistics``).

The inputs are clustered as the test patches are: a few signs (places), each seen several times,
with very different per-sign values. Each expected interval is recomputed here the slow, plain
way (a loop over resamples that pools the drawn groups' values), from the same draws of the same
generator, so a bug in the vectorised sums, the quantiles, the level or the grouping changes it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from tests.support import hand_bootstrap_t

from night_pipeline.evaluation.statistics import (
    Resampling,
    grouped_bootstrap_ci,
    grouped_bootstrap_interval,
    paired_comparison,
)

# three signs with very different values, unequal numbers of patches (a mean of sums over counts,
# not a mean of group means), labels out of sorted order
SIGNS = np.array(["c"] * 4 + ["a"] * 6 + ["b"] * 2)
VALUES = np.array([1.0, 2.0, 1.5, 0.5] + [20.0, 22.0, 19.0, 21.0, 20.5, 18.5] + [8.0, 9.0])


def _hand_bootstrap(values, groups, resampling, statistic=np.mean, method="linear"):
    """The bootstrap by sign written out: draw the signs as the module does (sorted labels, one
    ``integers`` call of shape (n_boot, signs)), pool every drawn sign's values, take the statistic."""
    labels = sorted(set(groups))
    members = [np.asarray(values, float)[np.asarray(groups) == g] for g in labels]
    rng = np.random.default_rng(resampling.seed)
    picks = rng.integers(0, len(labels), size=(resampling.n_boot, len(labels)))
    boot = [statistic(np.concatenate([members[p] for p in row])) for row in picks]
    alpha = (1 - resampling.level) / 2
    return np.quantile(boot, [alpha, 1 - alpha], method=method)


def _per_patch_interval(values, resampling):
    """What a bug resampling patches instead of signs would report."""
    rng = np.random.default_rng(resampling.seed)
    picks = rng.integers(0, len(values), size=(resampling.n_boot, len(values)))
    alpha = (1 - resampling.level) / 2
    return np.quantile(np.asarray(values)[picks].mean(1), [alpha, 1 - alpha])


@pytest.mark.parametrize("resampling", [Resampling(500, 0.95, 0), Resampling(300, 0.8, 7)])
def test_the_grouped_interval_is_the_hand_resampled_one_by_sign(resampling):
    mean, lo, hi = grouped_bootstrap_ci(VALUES, SIGNS, resampling)
    assert mean == pytest.approx(VALUES.mean())  # the patches' mean, not the signs' (9.97)
    assert mean == pytest.approx(143.0 / 12)
    assert (lo, hi) == pytest.approx(tuple(_hand_bootstrap(VALUES, SIGNS, resampling)), rel=1e-12)
    p_lo, p_hi = _per_patch_interval(VALUES, resampling)
    assert hi - lo > 1.5 * (p_hi - p_lo)  # three signs carry less information than twelve patches


def test_the_level_and_the_seed_are_the_ones_given():
    wide = grouped_bootstrap_ci(VALUES, SIGNS, Resampling(400, 0.95, 3))
    narrow = grouped_bootstrap_ci(VALUES, SIGNS, Resampling(400, 0.5, 3))
    assert narrow[1] > wide[1] and narrow[2] < wide[2]
    other_seed = grouped_bootstrap_ci(VALUES, SIGNS, Resampling(400, 0.5, 4))
    assert other_seed[1:] != narrow[1:]


@pytest.mark.parametrize("interval", [grouped_bootstrap_ci, grouped_bootstrap_interval])
def test_one_sign_has_no_spread_and_no_value_no_interval(interval):
    assert interval([3.0, 5.0], ["s", "s"], resampling=Resampling(50)) == pytest.approx((4.0, 4.0, 4.0))
    assert interval([7.0], ["s"], resampling=Resampling(50)) == (7.0, 7.0, 7.0)  # one patch is a value
    assert all(np.isnan(interval([], [], resampling=Resampling(50))))


# six signs, the proposed method better on four by very different margins, worse on two
PAIRED_SIGNS = np.repeat(["s1", "s2", "s3", "s4", "s5", "s6"], [3, 2, 4, 2, 3, 2])
PER_SIGN_DIFFERENCE = {"s1": 9.0, "s2": 0.5, "s3": 3.0, "s4": -2.0, "s5": 6.0, "s6": -0.75}


def _paired_inputs():
    rng = np.random.default_rng(11)
    other = rng.uniform(0, 10, len(PAIRED_SIGNS))
    wobble = np.tile([0.25, -0.25], len(PAIRED_SIGNS) // 2)  # within-sign spread, sign means kept
    diff = np.array([PER_SIGN_DIFFERENCE[s] for s in PAIRED_SIGNS])
    diff = diff + np.where(np.isin(PAIRED_SIGNS, ["s1", "s3", "s5"]), 0.0, wobble)
    return pd.Series(other + diff), pd.Series(other), pd.Series(PAIRED_SIGNS), diff


def test_the_paired_comparison_is_the_hand_computed_one_by_sign():
    proposed, other, signs, diff = _paired_inputs()
    resampling = Resampling(600, 0.95, 2)
    out = paired_comparison(proposed, other, signs, resampling)
    assert out["groups"] == 6
    assert out["mean_difference"] == pytest.approx(diff.mean())
    lo, hi = hand_bootstrap_t(diff, PAIRED_SIGNS, resampling.n_boot, resampling.seed)
    assert (out["ci_low"], out["ci_high"]) == pytest.approx((lo, hi), rel=1e-9)
    # Wilcoxon over the six per-sign mean differences (the independent units), not the 16 patches
    per_sign = [np.mean(diff[PAIRED_SIGNS == s]) for s in sorted(PER_SIGN_DIFFERENCE)]
    assert per_sign == pytest.approx(list(PER_SIGN_DIFFERENCE.values()))
    assert out["wilcoxon_p"] == pytest.approx(stats.wilcoxon(per_sign).pvalue)
    # exact: the negatives' ranks sum to 3 + 2 = 5; 10 of the 64 sign patterns sum to <= 5; two-sided
    assert out["wilcoxon_p"] == pytest.approx(2 * 10 / 64)
    assert out["wilcoxon_p"] != pytest.approx(stats.wilcoxon(diff).pvalue)


def test_the_paired_difference_is_proposed_minus_other():
    proposed, other, signs, _ = _paired_inputs()
    ahead = paired_comparison(proposed, other, signs, Resampling(200))
    behind = paired_comparison(other, proposed, signs, Resampling(200))
    assert behind["mean_difference"] == pytest.approx(-ahead["mean_difference"])
    assert (behind["ci_low"], behind["ci_high"]) == pytest.approx((-ahead["ci_high"], -ahead["ci_low"]))


def test_signs_without_a_difference_leave_the_wilcoxon_test():
    """Zero per-sign differences are dropped (scipy's 'wilcox' rule on the sign means); one
    non-zero sign left gives no test."""
    signs = pd.Series(["a", "a", "b", "b", "c", "d", "e"])
    other = pd.Series(np.zeros(7))
    proposed = pd.Series([1.0, -1.0, 2.0, 2.0, 3.0, -0.5, 4.0])  # sign a: mean difference 0
    out = paired_comparison(proposed, other, signs, Resampling(100))
    assert out["groups"] == 5
    assert out["wilcoxon_p"] == pytest.approx(stats.wilcoxon([2.0, 3.0, -0.5, 4.0]).pvalue)
    two = paired_comparison(pd.Series([1.0, 3.0]), pd.Series(np.zeros(2)), pd.Series(["a", "b"]))
    assert two["wilcoxon_p"] == pytest.approx(0.5)  # exact, two signs both ahead: 2 x 1/4
    lone = paired_comparison(pd.Series([1.0, -1.0, 2.0]), pd.Series(np.zeros(3)), pd.Series(["a", "a", "b"]))
    assert np.isnan(lone["wilcoxon_p"])


# median errors of the map localizer's queries, five places of very different quality
ERRORS = np.array([0.11, 0.23, 0.35, 1.4, 1.9, 6.2, 7.7, 0.05, 0.08, 0.12, 3.3, 2.6, 0.42, 0.61])
PLACES = np.array(["p2"] * 3 + ["p1"] * 2 + ["p3"] * 2 + ["p0"] * 3 + ["p4"] * 2 + ["p5"] * 2)


@pytest.mark.parametrize("resampling", [Resampling(300, 0.9, 5), Resampling(300, 0.95, 6)])
def test_the_median_interval_is_the_hand_resampled_one_by_place(resampling):
    """``grouped_bootstrap_interval`` pools the drawn places' values and takes the statistic;
    the interval is an observed value (the inverted CDF)."""
    med, lo, hi = grouped_bootstrap_interval(ERRORS, PLACES, np.median, resampling)
    assert med == pytest.approx(np.median(ERRORS))
    expected = _hand_bootstrap(ERRORS, PLACES, resampling, np.median, method="inverted_cdf")
    assert (lo, hi) == (expected[0], expected[1])
    assert lo < med < hi


def test_failures_are_infinite_errors_and_the_interval_stays_defined():
    """Failures (no pose) are infinite errors: the interval's bound is inf, never inf - inf = nan."""
    errors = np.array([0.1, 0.2, np.inf, 0.3, 5.0, 6.0, np.inf, np.inf, 0.15, 0.25, 0.2])
    places = np.array(["p2", "p2", "p2", "p1", "p1", "p3", "p3", "p3", "p4", "p4", "p4"])
    resampling = Resampling(300, 0.9, 5)
    med, lo, hi = grouped_bootstrap_interval(errors, places, np.median, resampling)
    assert med == pytest.approx(0.3)
    expected = _hand_bootstrap(errors, places, resampling, np.median, method="inverted_cdf")
    assert (lo, hi) == (expected[0], expected[1])
    assert np.isinf(hi) and np.isfinite(lo)  # some resamples draw mostly the failing place


def test_the_share_interval_is_a_mean_of_zero_one_outcomes_by_place():
    """The map localizer's headline share (0.75 within 0.5 m and 5 degrees) is
    ``grouped_bootstrap_ci`` of 0/1 outcomes: its interval is the hand-resampled one by place."""
    ok = np.array([1, 1, 1, 0, 1, 1, 0, 0, 1, 1, 1, 1], float)
    places = np.repeat(["q1", "q2", "q3", "q4"], 3)
    resampling = Resampling(400, 0.95, 0)
    share, lo, hi = grouped_bootstrap_ci(ok, places, resampling)
    assert share == pytest.approx(0.75)
    assert (lo, hi) == pytest.approx(tuple(_hand_bootstrap(ok, places, resampling)), rel=1e-12)
