"""Match counting on constructed images with a known answer, and the grouped statistics."""

from __future__ import annotations

import cv2
import numpy as np
import pandas as pd
import pytest

from night_pipeline.evaluation.matching import count_matches, image_quality, make_orb
from night_pipeline.evaluation.statistics import Resampling, grouped_bootstrap_ci, paired_comparison

ORB = {
    "nfeatures": 500,
    "scaleFactor": 1.2,
    "nlevels": 4,
    "edgeThreshold": 12,
    "patchSize": 12,
    "fastThreshold": 10,
}


def _patch(seed: int, size: int = 128) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.full((size, size), 90, np.uint8)
    for _ in range(25):
        c = tuple(int(v) for v in rng.integers(0, size, 2))
        cv2.circle(img, c, int(rng.integers(3, 12)), int(rng.integers(0, 255)), -1)
        p, q = rng.integers(0, size, (2, 2))
        cv2.rectangle(img, tuple(int(v) for v in p), tuple(int(v) for v in q), int(rng.integers(0, 255)), 2)
    return img


def test_identical_patches_match_everywhere_at_the_same_position():
    img = _patch(0)
    c = count_matches(img, img, make_orb(ORB))
    assert c.keypoints_query == c.keypoints_reference > 50
    assert c.aligned_matches == c.thesis_matches == c.keypoints_query
    assert c.ransac_inliers >= 0.95 * c.thesis_matches


def test_a_shifted_copy_matches_only_when_the_offset_is_known():
    big = _patch(1, 160)
    a, b = big[10:138, 10:138], big[16:144, 13:141]  # a pixel (x, y) of a is (x - 3, y - 6) in b
    orb = make_orb(ORB)
    known = count_matches(a, b, orb, offset=(-3.0, -6.0))
    assert known.aligned_matches > 0.6 * known.thesis_matches > 20
    assert count_matches(a, b, orb).aligned_matches < 0.2 * known.aligned_matches


def test_unrelated_patches_give_raw_matches_but_few_aligned_ones():
    a, b = _patch(2), _patch(3)
    c = count_matches(a, b, make_orb(ORB))
    # the cross-checked matcher pairs many keypoints anyway: this is the chance floor
    assert c.thesis_matches > 20
    assert c.aligned_matches <= 0.1 * c.thesis_matches
    assert c.ransac_inliers < 0.5 * c.thesis_matches


def test_a_black_patch_has_no_keypoints_and_no_matches():
    c = count_matches(np.zeros((128, 128), np.uint8), _patch(4), make_orb(ORB))
    assert c.keypoints_query == c.thesis_matches == c.aligned_matches == 0


def test_opencv_default_border_leaves_fewer_keypoints_on_a_128px_patch():
    img = _patch(5)
    default = count_matches(img, img, cv2.ORB_create())
    tuned = count_matches(img, img, make_orb(ORB))
    assert default.keypoints_query < tuned.keypoints_query
    with pytest.raises(ValueError, match="unknown ORB setting"):
        make_orb({"threshold": 3})


def test_image_quality_uses_an_explicit_data_range():
    img = _patch(6)
    same = image_quality(img, img)
    assert same["ssim"] == pytest.approx(1.0) and same["mae"] == 0 and same["psnr"] == 100.0
    noisy = np.clip(img + np.random.default_rng(0).normal(0, 10, img.shape), 0, 255).astype(np.uint8)
    q = image_quality(noisy, img)
    assert q["psnr"] == pytest.approx(10 * np.log10(255**2 / np.mean((noisy.astype(float) - img) ** 2)))
    assert 0 < q["ssim"] < 1 and q["mae"] > 5


def test_grouped_bootstrap_is_wider_than_the_patch_level_one():
    rng = np.random.default_rng(0)
    groups = np.repeat(np.arange(5), 10)
    values = np.repeat(rng.normal(50, 20, 5), 10) + rng.normal(0, 1, 50)
    mean, lo, hi = grouped_bootstrap_ci(values, groups, Resampling(seed=1))
    _, plo, phi = grouped_bootstrap_ci(values, np.arange(50), Resampling(seed=1))
    assert lo < mean < hi and (hi - lo) > 2 * (phi - plo)
    assert mean == pytest.approx(values.mean())


def test_paired_comparison_finds_a_consistent_improvement():
    groups = pd.Series(np.repeat(np.arange(8), 5))
    other = pd.Series(np.random.default_rng(1).normal(20, 5, 40))
    better = paired_comparison(other + 10, other, groups)
    assert better["mean_difference"] == pytest.approx(10)
    assert better["ci_low"] == pytest.approx(10) and better["wilcoxon_p"] < 0.05
    same = paired_comparison(other, other.sample(frac=1, random_state=0).reset_index(drop=True), groups)
    assert same["ci_low"] < 0 < same["ci_high"]
