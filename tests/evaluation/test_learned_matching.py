"""Known answers of the learned-feature counts beside the thesis's ORB counts: a mapping.features
configuration's own extractor and matcher (ALIKED + LightGlue here) on constructed 128-px patches."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from night_pipeline.evaluation.matching import count_local_matches, keep_inside
from night_pipeline.evaluation.scoring import feature_confs
from night_pipeline.mapping.features import LocalFeatures, extract


def _patch(seed: int, size: int = 128) -> np.ndarray:
    """Circles and rectangle outlines of random grey levels (tests/evaluation/test_matching.py's)."""
    rng = np.random.default_rng(seed)
    img = np.full((size, size), 90, np.uint8)
    for _ in range(25):
        c = tuple(int(v) for v in rng.integers(0, size, 2))
        cv2.circle(img, c, int(rng.integers(3, 12)), int(rng.integers(0, 255)), -1)
        p, q = rng.integers(0, size, (2, 2))
        cv2.rectangle(img, tuple(int(v) for v in p), tuple(int(v) for v in q), int(rng.integers(0, 255)), 2)
    return img


# the learned configuration with fewer keypoints, as the evaluation's patch override sets it
ALIKED = {"base": "aliked_lightglue", "max_keypoints": 256}


def _tile_shuffle(img: np.ndarray, tile: int = 16, seed: int = 0) -> np.ndarray:
    """The patch's 16-px tiles in a random order: the same local content at the wrong places."""
    n = img.shape[0] // tile
    tiles = img.reshape(n, tile, n, tile).transpose(0, 2, 1, 3).reshape(n * n, tile, tile)
    tiles = tiles[np.random.default_rng(seed).permutation(n * n)]
    return tiles.reshape(n, n, tile, tile).transpose(0, 2, 1, 3).reshape(img.shape)


@pytest.fixture(scope="module")
def day():
    img = _patch(0)
    return img, extract(img, ALIKED)


def test_aliked_runs_on_a_128px_patch_without_resizing(day):
    img, f = day
    assert img.shape == (128, 128) and len(f) == 256 and f.image_size == (128, 128)
    # keypoints in the patch's own pixels (ALIKED pads to a multiple of 32 inside: 128 needs none)
    assert f.points.min() >= 0 and f.points.max() <= 127 and f.points[:, 0].max() > 100


def test_a_patch_identical_to_its_day_patch_matches_almost_every_keypoint_in_place(day):
    _, f = day
    c = count_local_matches(f, f, ALIKED)
    assert c.keypoints_query == c.keypoints_reference == 256
    assert c.ransac_inliers == c.aligned_matches == c.thesis_matches >= 0.95 * 256


def test_a_darkened_patch_still_matches_with_learned_features(day):
    img, f = day
    c = count_local_matches(extract((img // 6).astype(np.uint8), ALIKED), f, ALIKED)
    assert c.ransac_inliers >= 0.5 * 256 and c.aligned_matches >= 0.5 * 256


def test_a_tile_shuffled_patch_matches_at_chance(day):
    img, f = day
    c = count_local_matches(extract(_tile_shuffle(img), ALIKED), f, ALIKED)
    assert c.aligned_matches <= 3 and c.ransac_inliers <= 10


def test_a_shifted_copy_has_ransac_inliers_but_no_aligned_matches():
    big = _patch(1, 160)
    a, b = big[10:138, 10:138], big[16:144, 13:141]  # (x, y) of a is (x - 3, y - 6) in b
    c = count_local_matches(extract(a, ALIKED), extract(b, ALIKED), ALIKED, tolerance_px=3.0)
    # the homography absorbs the shift; the alignment check (same position) does not
    assert c.ransac_inliers >= 0.6 * 256 and c.aligned_matches <= 5


def test_matches_of_two_swapped_halves_are_not_all_one_homographys_inliers():
    img = _patch(1)
    swapped = np.hstack([img[:, 64:], img[:, :64]])  # two translations, +64 and -64 px
    c = count_local_matches(extract(swapped, ALIKED), extract(img, ALIKED), ALIKED)
    assert c.thesis_matches >= 60 and c.aligned_matches == 0
    assert c.ransac_inliers <= 0.7 * c.thesis_matches  # RANSAC keeps one half's


def test_features_outside_the_mask_are_dropped():
    f = LocalFeatures(np.float32([[1, 1], [10.4, 20.6], [30, 5]]), np.eye(3, dtype=np.float32), (40, 30))
    mask = np.zeros((30, 40), bool)
    mask[21, 10] = mask[5, 30] = True
    kept = keep_inside(f, mask)
    np.testing.assert_array_equal(kept.points, np.float32([[10.4, 20.6], [30, 5]]))
    assert kept.descriptors.tolist() == [[0, 1, 0], [0, 0, 1]]
    assert kept.image_size == (40, 30)


def test_the_feature_list_names_orb_and_configurations_of_mapping_features():
    assert feature_confs({}, "patches") == {}  # the thesis's ORB alone
    assert feature_confs({"features": ["orb"]}, "frames") == {}
    confs = feature_confs(
        {"features": ["orb", "aliked_lightglue"], "feature_overrides": {"patches": {"max_keypoints": 256}}},
        "patches",
    )
    assert list(confs) == ["aliked_lightglue"] and confs["aliked_lightglue"]["max_keypoints"] == 256
    assert confs["aliked_lightglue"]["matcher"]["name"] == "lightglue"
    frames = feature_confs(
        {"features": ["orb", "aliked_lightglue"], "feature_overrides": {"patches": {"max_keypoints": 256}}},
        "frames",
    )
    assert frames["aliked_lightglue"]["max_keypoints"] == 1024  # mapping.features.CONFS's own
    with pytest.raises(ValueError, match="lacks 'orb'"):
        feature_confs({"features": ["aliked_lightglue"]}, "patches")
    with pytest.raises(ValueError, match=r"unknown: \['superpoint'\]"):
        feature_confs({"features": ["orb", "superpoint"]}, "patches")
    with pytest.raises(ValueError, match="each name once"):
        feature_confs({"features": ["orb", "orb"]}, "patches")
    with pytest.raises(ValueError, match="must be a list"):
        feature_confs({"features": "orb"}, "patches")


def test_conf_qualitys_aliked_with_nearest_neighbours_separates_the_same_patch_from_its_shuffle():
    (conf,) = feature_confs(
        {"features": ["orb", "aliked_nn_fast"], "feature_overrides": {"patches": {"max_keypoints": 256}}},
        "patches",
    ).values()
    img = _patch(0)
    f = extract(img, conf)
    same = count_local_matches(f, f, conf)
    assert same.ransac_inliers == same.aligned_matches == same.thesis_matches == 256
    shuffled = count_local_matches(extract(_tile_shuffle(img), conf), f, conf)
    assert shuffled.thesis_matches <= 3 and shuffled.ransac_inliers == 0
