"""Known answers for the survivors of mutation testing in evaluation/ that change a committed figure:
the interval level of the place-resampled median (map localization's median errors), the level
and the one-place case of the shares' and paired shares' intervals, SSIM's window and channels
(the matching table's SSIM column), and the thresholds of the verified count."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from skimage.metrics import structural_similarity

from night_pipeline.evaluation.matching import count_matches, image_quality, make_orb
from night_pipeline.evaluation.statistics import (
    Resampling,
    cluster_wilson_interval,
    grouped_bootstrap_interval,
    paired_share_interval,
)


def test_the_place_resampled_interval_has_the_level_asked_for():
    """Two places, one value each (0 and 10), the mean: a resample's mean is 0, 5 or 10 with
    chances 1/4, 1/2, 1/4. At level 0.4 the interval's ends are the 30 % and 70 % quantiles,
    both 5; at 0.95 the 2.5 % and 97.5 % ones, 0 and 10."""
    values, places = np.array([0.0, 10.0]), np.array(["p", "q"])
    narrow = grouped_bootstrap_interval(values, places, np.mean, Resampling(n_boot=4000, level=0.4, seed=1))
    assert narrow == (5.0, 5.0, 5.0)
    wide = grouped_bootstrap_interval(values, places, np.mean, Resampling(n_boot=4000, level=0.95, seed=1))
    assert wide == (5.0, 0.0, 10.0)
    assert all(np.isnan(grouped_bootstrap_interval(np.array([]), np.array([]), np.median)))


def test_share_intervals_take_their_level_and_a_single_frame_has_a_share():
    hits = np.array([1, 1, 0, 1, 0, 1, 1, 1, 0, 1], float)
    places = np.repeat(["a", "b", "c", "d", "e"], 2)
    share, lo95, hi95 = cluster_wilson_interval(hits, places, 0.95)
    share50, lo50, hi50 = cluster_wilson_interval(hits, places, 0.5)
    assert share == share50 == 0.7 and lo95 < lo50 < 0.7 < hi50 < hi95
    one = cluster_wilson_interval(np.array([1.0]), np.array(["a"]))
    assert one[0] == 1.0
    assert all(np.isnan(cluster_wilson_interval(np.array([]), np.array([]))))
    reference = np.array([0, 1, 0, 1, 0, 0, 1, 0, 0, 1], float)
    diff, dlo95, dhi95 = paired_share_interval(hits, reference, places, 0.95)
    diff50, dlo50, dhi50 = paired_share_interval(hits, reference, places, 0.5)
    assert diff == pytest.approx(0.3) and diff50 == pytest.approx(0.3) and dlo95 < dlo50 < 0.3 < dhi50 < dhi95
    assert paired_share_interval(np.array([1.0]), np.array([0.0]), np.array(["a"]))[0] == 1.0
    assert all(np.isnan(paired_share_interval(np.array([]), np.array([]), np.array([]))))


def _texture(shape=(48, 64), seed=0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur(rng.uniform(0, 255, shape).astype(np.float32), (0, 0), 1.2).astype(np.uint8)


def test_ssim_is_scikit_images_with_a_7_px_window_and_colour_channels():
    a, b = _texture(), _texture(seed=1)
    b = ((a.astype(int) + b.astype(int)) // 2).astype(np.uint8)
    got = image_quality(b, a)
    assert got["ssim"] == pytest.approx(structural_similarity(b * 1.0, a * 1.0, data_range=255.0, win_size=7))
    assert got["ssim"] != pytest.approx(structural_similarity(b * 1.0, a * 1.0, data_range=255.0, win_size=3))
    mse = np.mean((a.astype(float) - b) ** 2)
    assert (
        got["psnr"] == pytest.approx(10 * np.log10(255.0**2 / mse))
        and got["mae"] == np.abs(a * 1.0 - b).mean()
    )
    rgb_a, rgb_b = np.dstack([a, a[::-1], a[:, ::-1]]), np.dstack([b, b[::-1], b[:, ::-1]])
    rgb = image_quality(rgb_b, rgb_a)["ssim"]
    assert rgb == pytest.approx(
        structural_similarity(rgb_b * 1.0, rgb_a * 1.0, data_range=255.0, win_size=7, channel_axis=-1)
    )
    # a 6 x 5 patch: the window shrinks to the largest odd side that fits, 5
    small = image_quality(b[:6, :5], a[:6, :5])["ssim"]
    assert small == pytest.approx(
        structural_similarity(b[:6, :5] * 1.0, a[:6, :5] * 1.0, data_range=255.0, win_size=5)
    )
    assert image_quality(a, a)["psnr"] == 100.0  # identical images: capped, not infinite


def test_the_verified_counts_thresholds_are_the_ones_given():
    """A day patch and its converted copy shifted by 2 px: every match lands 2 px off, inside a
    3 px tolerance and outside a 1 px one; bent by a sine of 1.5 px, a 0.5 px RANSAC threshold
    keeps fewer homography inliers than an 8 px one."""
    day = _texture((128, 128), seed=3)
    orb = make_orb({"nfeatures": 500, "edgeThreshold": 12, "patchSize": 12, "fastThreshold": 5, "nlevels": 4})
    shifted = np.roll(day, 2, axis=1)
    near = count_matches(shifted, day, orb, tolerance_px=3.0, ransac_threshold_px=3.0)
    far = count_matches(shifted, day, orb, tolerance_px=1.0, ransac_threshold_px=3.0)
    assert near.aligned_matches > 20 and far.aligned_matches < near.aligned_matches / 4
    xs, ys = np.meshgrid(np.arange(128, dtype=np.float32), np.arange(128, dtype=np.float32))
    bent = cv2.remap(day, xs + 1.5 * np.sin(ys / 9.0), ys + 1.5 * np.cos(xs / 11.0), cv2.INTER_LINEAR)
    tight = count_matches(bent, day, orb, tolerance_px=5.0, ransac_threshold_px=0.5)
    loose = count_matches(bent, day, orb, tolerance_px=5.0, ransac_threshold_px=8.0)
    assert tight.thesis_matches == loose.thesis_matches and tight.ransac_inliers < loose.ransac_inliers


def test_the_cluster_t_interval_by_hand():
    """Three places of two frames: (1, 1), (0, 0), (1, 0). Mean 0.5; residual sums per place +1,
    -1, 0; CR1 variance 3/2 * 2 / 6^2 = 1/12; Student's t at 2 degrees of freedom."""
    from scipy import stats

    from night_pipeline.evaluation.statistics import cluster_t_interval

    values, places = np.array([1.0, 1.0, 0.0, 0.0, 1.0, 0.0]), np.repeat(["a", "b", "c"], 2)
    half = stats.t.ppf(0.975, 2) * np.sqrt(1 / 12)
    assert cluster_t_interval(values, places) == pytest.approx((0.5, 0.5 - half, 0.5 + half))
    half90 = stats.t.ppf(0.95, 2) * np.sqrt(1 / 12)
    assert cluster_t_interval(values, places, 0.9) == pytest.approx((0.5, 0.5 - half90, 0.5 + half90))
    # two places: t at 1 degree of freedom, variance 2/1 * (1 + 1) / 4^2 = 1/4
    two = cluster_t_interval(values[:4], places[:4])
    assert two == pytest.approx((0.5, 0.5 - stats.t.ppf(0.975, 1) * 0.5, 0.5 + stats.t.ppf(0.975, 1) * 0.5))
    one = cluster_t_interval(values[:2], places[:2])
    assert one[0] == 1.0 and np.isnan(one[1]) and np.isnan(one[2])
    assert all(np.isnan(cluster_t_interval(np.array([]), np.array([]))))


def test_wilsons_interval_by_hand_at_the_effective_sample_size():
    """6 of 12 at z = 2: Wilson's interval is [0.25, 0.75]; with twice the binomial variance (design
    effect 2) the effective sample is 6 and the interval 0.5 -/+ 2 sqrt(0.25/6 + 1/36) / (5/3)."""
    from night_pipeline.evaluation.statistics import _wilson

    binomial = 0.25 / 12
    assert np.allclose(_wilson(0.5, binomial, 12.0, 2.0), (0.25, 0.75))
    half = 2 * np.sqrt(0.25 / 6 + 4 / (4 * 36)) / (1 + 4 / 6)
    assert np.allclose(_wilson(0.5, 2 * binomial, 12.0, 2.0), (0.5 - half, 0.5 + half))
    # a variance below the binomial one is no design effect below 1: the plain Wilson interval
    assert np.allclose(_wilson(0.5, binomial / 3, 12.0, 2.0), (0.25, 0.75))
    # 9 of 12: centre (0.75 + 4/24) / (4/3), half 2 sqrt(0.1875/12 + 4/576) / (4/3)
    centre, half = (0.75 + 4 / 24) / (4 / 3), 2 * np.sqrt(0.1875 / 12 + 4 / 576) / (4 / 3)
    assert np.allclose(_wilson(0.75, 0.1875 / 12, 12.0, 2.0), (centre - half, centre + half))


def test_the_share_interval_by_hand_at_four_places():
    """Four places of two frames, hits (1, 1), (0, 0), (1, 0), (1, 1): share 5/8; residual sums
    0.75, -1.25, -0.25, 0.75; CR1 variance 4/3 * 2.75 / 64; design effect against the binomial
    0.625 * 0.375 / 8; Wilson at the effective sample size with Student's t at 3 degrees of freedom."""
    from scipy import stats

    hits, places = np.array([1, 1, 0, 0, 1, 0, 1, 1], float), np.repeat(["a", "b", "c", "d"], 2)
    share, var, binomial = 5 / 8, 4 / 3 * 2.75 / 64, 0.625 * 0.375 / 8
    n_eff, z = 8 / (var / binomial), stats.t.ppf(0.975, 3)
    centre = (share + z * z / (2 * n_eff)) / (1 + z * z / n_eff)
    half = z * np.sqrt(share * (1 - share) / n_eff + z * z / (4 * n_eff**2)) / (1 + z * z / n_eff)
    assert cluster_wilson_interval(hits, places) == pytest.approx((share, centre - half, centre + half))
    two = cluster_wilson_interval(hits[:4], places[:4])  # two places: an interval, not NaN
    assert two[0] == 0.5 and 0.0 <= two[1] < 0.5 < two[2] <= 1.0
