"""Known answers for the match counts behind every matching table (evaluation.matching).

Constructed descriptors and positions make each count computable by hand: which keypoint a
Hamming matcher pairs, which matches lie within the alignment tolerance (a boundary of exactly
3 px), how many a RANSAC homography keeps, which keypoints a mask keeps at the image's edges, and
the image measures against scikit-image called by hand.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from night_pipeline.evaluation.matching import (
    MatchCounts,
    count_feature_matches,
    count_local_matches,
    count_matches,
    draw_matches,
    image_quality,
    keep_inside,
    make_orb,
)
from night_pipeline.mapping.features import LocalFeatures


def _descriptors(n: int, seed: int = 0) -> np.ndarray:
    """``n`` 32-byte ORB-like descriptors far apart in Hamming distance."""
    return np.random.default_rng(seed).integers(0, 256, (n, 32), dtype=np.uint8)


def test_no_descriptors_on_either_side_give_zero_counts_and_the_keypoint_numbers():
    points, desc = np.float32([[5, 5], [9, 9], [20, 3]]), _descriptors(3)
    empty = (np.zeros((0, 2), np.float32), None)
    assert count_feature_matches((points, None), (points, desc), 3.0, 3.0) == MatchCounts(3, 3, 0, 0, 0)
    assert count_feature_matches((points, desc), (points[:2], None), 3.0, 3.0) == MatchCounts(3, 2, 0, 0, 0)
    assert count_feature_matches(empty, (points, desc), 3.0, 3.0) == MatchCounts(0, 3, 0, 0, 0)
    assert count_feature_matches((points, desc), empty, 3.0, 3.0) == MatchCounts(3, 0, 0, 0, 0)


def test_the_matcher_is_hamming_not_euclidean():
    """One query descriptor, two candidates: ``a`` one bit away (Euclidean 128 away), ``b`` eight
    bits away (Euclidean 1 away). Hamming pairs it with ``a``, which sits at the same position."""
    q = np.zeros((1, 32), np.uint8)
    q[0, 0] = 0b10000000
    a, b = np.zeros((1, 32), np.uint8), np.zeros((1, 32), np.uint8)
    b[0, 0] = 0b01111111
    query = (np.float32([[10, 10]]), q)
    reference = (np.float32([[10, 10], [60, 60]]), np.vstack([a, b]))
    assert count_feature_matches(query, reference, 3.0, 3.0) == MatchCounts(1, 2, 1, 1, 0)


def test_an_aligned_match_is_within_the_tolerance_inclusive():
    """Six identical descriptors, the references displaced by exactly 3 px (three), by 3.01 px
    (two) and by 0 (one): with a 3 px tolerance four are aligned; with the offset (3, 0) the three
    at (3, 0) land on the spot and the rest are 3 px off or more."""
    desc = _descriptors(6)
    pq = np.float32([[10, 10], [40, 10], [70, 10], [10, 40], [40, 40], [70, 40]])
    shift = np.float32([[3, 0], [0, 3], [3, 0], [3.01, 0], [0, 3.01], [0, 0]])
    counts = count_feature_matches((pq, desc), (pq + shift, desc), 3.0, 3.0)
    assert (counts.thesis_matches, counts.aligned_matches) == (6, 4)
    # after the offset (3, 0): 0 px off twice, 0.01 px once, 3 px once, 4.2 px twice
    moved = [count_feature_matches((pq, desc), (pq + shift, desc), tol, 3.0, offset=(3.0, 0.0))
             for tol in (0.005, 0.5, 3.0)]
    assert [c.aligned_matches for c in moved] == [2, 3, 4]


def _homography_pairs(n_inliers: int, outliers: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """``n_inliers`` points mapped exactly by a homography (a 2x zoom about (50, 50) and a shift),
    then one point per ``outliers`` entry displaced from its image by that many pixels."""
    rng = np.random.default_rng(3)
    src = rng.uniform(0, 100, (n_inliers + len(outliers), 2)).astype(np.float32)
    dst = (src - 50) * 2.0 + np.float32([60, 40])
    for i, off in enumerate(outliers):
        dst[n_inliers + i] += np.float32([off, 0.0])
    return src, dst


def test_ransac_keeps_the_points_a_homography_maps_within_its_threshold():
    src, dst = _homography_pairs(12, [2.5, 2.5, 40.0, 55.0])
    desc = _descriptors(len(src))
    # 3 px: the twelve exact points and the two 2.5 px off; the far two are outliers
    assert count_feature_matches((src, desc), (dst, desc), 3.0, 3.0).ransac_inliers == 14
    # 2 px: the twelve only
    assert count_feature_matches((src, desc), (dst, desc), 3.0, 2.0).ransac_inliers == 12


def test_four_matches_are_enough_for_a_homography_three_are_not():
    src, dst = _homography_pairs(4, [])
    desc = _descriptors(4)
    assert count_feature_matches((src, desc), (dst, desc), 3.0, 3.0).ransac_inliers == 4
    assert count_feature_matches((src[:3], desc[:3]), (dst[:3], desc[:3]), 3.0, 3.0).ransac_inliers == 0


def _local(points, descriptors, size=(100, 100)) -> LocalFeatures:
    return LocalFeatures(np.asarray(points, np.float32), np.asarray(descriptors, np.float32), size)


def test_local_matches_of_a_learned_configuration_are_verified_as_orbs_are():
    """Nearest-neighbour configuration (``aliked_nn_fast``'s matcher on given descriptors): the
    same known answers as ORB's — RANSAC at the threshold given, alignment, empty sides."""
    src, dst = _homography_pairs(12, [2.5, 2.5, 40.0, 55.0])
    desc = np.eye(len(src), 16, dtype=np.float32)
    fq, fr = _local(src, desc), _local(dst, desc)
    conf = {"base": "aliked_nn_fast"}
    at3 = count_local_matches(fq, fr, conf, 3.0, 3.0)
    assert (at3.thesis_matches, at3.ransac_inliers) == (16, 14)
    assert count_local_matches(fq, fr, conf, 3.0, 2.0).ransac_inliers == 12
    same = count_local_matches(fq, _local(src, desc), conf, 3.0, 3.0)
    assert same == MatchCounts(16, 16, 16, 16, 16)
    none = _local(np.zeros((0, 2)), np.zeros((0, 16)))
    assert count_local_matches(none, fr, conf, 3.0, 3.0) == MatchCounts(0, 16, 0, 0, 0)
    assert count_local_matches(fq, none, conf, 3.0, 3.0) == MatchCounts(16, 0, 0, 0, 0)


def _orb_image() -> np.ndarray:
    """Random 8-px blocks, softened: ~490 ORB keypoints at one level, every one distinct."""
    rng = np.random.default_rng(1)
    blocks = np.kron(rng.integers(0, 256, (20, 25)), np.ones((8, 8))).astype(np.uint8)
    return cv2.GaussianBlur(blocks, (3, 3), 0)


ONE_LEVEL_ORB = {"nlevels": 1, "edgeThreshold": 15, "patchSize": 15, "fastThreshold": 10}


def _shifted(image: np.ndarray, dx: int, dy: int) -> np.ndarray:
    out = np.zeros_like(image)
    out[dy:, dx:] = image[: image.shape[0] - dy, : image.shape[1] - dx]
    return out


def test_count_matches_uses_a_3_px_tolerance_by_default():
    """One ORB level (integer keypoints) and the reference the query shifted by whole pixels:
    every correct match is displaced by exactly (3, 0), inside the default 3 px, or by (3, 2),
    3.6 px, outside it and inside 4 px."""
    orb = make_orb(ONE_LEVEL_ORB)
    query = _orb_image()
    for dx, dy, inside_default in ((3, 0, True), (3, 2, False)):
        reference = _shifted(query, dx, dy)
        kq, dq = orb.detectAndCompute(query, None)
        kr, dr = orb.detectAndCompute(reference, None)
        matches = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(dq, dr)
        shifts = np.float32([np.subtract(kr[m.trainIdx].pt, kq[m.queryIdx].pt) for m in matches])
        correct = int(np.all(shifts == (dx, dy), axis=1).sum())
        assert correct > 400 and correct == len(matches)
        counts = count_matches(query, reference, orb)
        assert counts.thesis_matches == len(matches)
        assert counts.aligned_matches == (correct if inside_default else 0)
        assert count_matches(query, reference, orb, tolerance_px=4.0).aligned_matches == correct


def test_count_matches_ransac_threshold_is_3_px_by_default():
    """The reference: the query shifted by (3, 2) with one band pasted again 3.6 px off that shift
    (its matches are homography inliers at 4 px, outliers at 3 px)."""
    orb = make_orb(ONE_LEVEL_ORB)
    query = _orb_image()
    reference = _shifted(query, 3, 2)
    reference[84:134, 26:86] = query[80:130, 20:80]  # displaced (6, 4): 3.6 px off the shift
    default = count_matches(query, reference, orb)
    assert default == count_matches(query, reference, orb, tolerance_px=3.0, ransac_threshold_px=3.0)
    wider = count_matches(query, reference, orb, ransac_threshold_px=4.0)
    assert default.ransac_inliers < wider.ransac_inliers < default.thesis_matches


def test_keep_inside_rounds_each_keypoint_to_its_pixel_and_clamps_it_to_the_image():
    """A 4 x 5 mask true on its border pixels' corners only; keypoints just outside the image
    (sub-pixel positions round to -1 or the width) count as the edge pixel they touch."""
    mask = np.zeros((4, 5), bool)
    mask[0, 0] = mask[3, 4] = True
    points = [[-0.6, -0.6], [0.2, 0.4], [4.6, 3.6], [3.4, 2.9], [1.0, 0.0], [4.0, -0.7]]
    kept = keep_inside(_local(points, np.arange(12).reshape(6, 2), (5, 4)), mask)
    np.testing.assert_array_equal(kept.points, np.float32(points[:3]))
    assert kept.descriptors[:, 0].tolist() == [0, 2, 4] and kept.image_size == (5, 4)
    mask[:] = False
    mask[0, 4] = True  # (x 4.0, y -0.7) touches the top-right pixel
    np.testing.assert_array_equal(keep_inside(_local(points, np.zeros((6, 2)), (5, 4)), mask).points,
                                  np.float32([[4.0, -0.7]]))


def test_image_quality_equals_scikit_image_with_the_largest_odd_window_and_exact_mae():
    from skimage.metrics import peak_signal_noise_ratio, structural_similarity

    rng = np.random.default_rng(4)
    for shape, win in (((6, 6), 5), ((4, 3), 3), ((12, 9), 7)):
        q = rng.integers(0, 256, shape, dtype=np.uint8)
        r = rng.integers(0, 256, shape, dtype=np.uint8)
        got = image_quality(q, r)
        expected = structural_similarity(q.astype(float), r.astype(float), data_range=255.0, win_size=win)
        assert got["ssim"] == pytest.approx(expected, abs=1e-12), shape
        psnr = peak_signal_noise_ratio(r.astype(float), q.astype(float), data_range=255.0)
        assert got["psnr"] == pytest.approx(psnr, abs=1e-12)
    dark, bright = np.full((8, 8), 10, np.uint8), np.full((8, 8), 20, np.uint8)
    assert image_quality(dark, bright)["mae"] == 10.0, "uint8 differences must not wrap around"
    assert image_quality(dark, dark)["psnr"] == 100.0
    with pytest.raises(ValueError, match=r"different shapes \(8, 8\) and \(4, 3\)"):
        image_quality(dark, np.zeros((4, 3), np.uint8))


def test_make_orb_takes_opencvs_setting_names_and_names_an_unknown_one():
    orb = make_orb({"nfeatures": 77, "firstLevel": 0, "WTA_K": 3, "scaleFactor": 1.5})
    assert (orb.getMaxFeatures(), orb.getWTA_K(), orb.getScaleFactor()) == (77, 3, 1.5)
    with pytest.raises(ValueError, match=r"unknown ORB setting\(s\) \['wta_k'\]"):
        make_orb({"wta_k": 3})


def test_draw_matches_draws_the_aligned_matches_only_in_green():
    """The figure of the report's example patches: the query and reference side by side, green
    lines for the matches within the tolerance; with a negative tolerance none is drawn."""
    orb = make_orb(ONE_LEVEL_ORB)
    image = _orb_image()
    drawn = draw_matches(image, image, orb, 3.0)
    assert drawn.shape == (160, 400, 3)
    green = (drawn[..., 1] == 255) & (drawn[..., 0] == 0) & (drawn[..., 2] == 0)
    assert green[:, :200].sum() > 1000 and green[:, 200:].sum() > 1000, "the aligned matches, both sides"
    none = draw_matches(image, image, orb, -1.0)
    assert not ((none[..., 1] == 255) & (none[..., 0] == 0) & (none[..., 2] == 0)).any()
