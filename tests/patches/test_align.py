"""Patch alignment: border handling, parallax refinement, pair cutting."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from night_pipeline.patches.align import align_object, centred_window, cut_pair


def test_centred_window_slides_inside_at_borders():
    assert centred_window(100, 100, 64, 640, 512) == (68, 68)
    assert centred_window(5, 3, 64, 640, 512) == (0, 0)
    assert centred_window(639, 511, 64, 640, 512) == (576, 448)
    with pytest.raises(ValueError, match="128-px patch does not fit a 100x100 frame"):
        centred_window(50, 50, 128, 100, 100)


def _scene(parallax=(5.0, -4.0)):
    rng = np.random.default_rng(0)
    background = cv2.GaussianBlur(rng.uniform(0, 255, (240, 320)).astype(np.float32), (0, 0), 2)
    background = cv2.normalize(background, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    sign = np.zeros((28, 28), np.uint8)
    cv2.circle(sign, (14, 14), 13, 230, -1)
    cv2.putText(sign, "5", (8, 21), cv2.FONT_HERSHEY_SIMPLEX, 0.6, 20, 2)
    day_to_night = np.array([[1.03, 0.01, -6.0], [-0.008, 1.02, 4.0], [1e-5, 0.0, 1.0]])
    night = cv2.warpPerspective(background, day_to_night, (320, 240))
    box = (150, 100, 178, 128)
    night[100:128, 150:178] = np.maximum(night[100:128, 150:178] // 3, sign)
    # the day sign sits where the frame homography predicts, shifted by parallax
    corner = np.linalg.inv(day_to_night) @ [150.0, 100.0, 1.0]
    px, py = corner[:2] / corner[2] + parallax
    day = background.copy()
    m = np.float32([[1, 0, px], [0, 1, py]])
    pasted = cv2.warpAffine(sign, m, (320, 240))
    mask = cv2.warpAffine(np.full_like(sign, 255), m, (320, 240)) > 128
    day[mask] = np.maximum(day[mask], pasted[mask])
    # the night tone curve is not linear, and the night is dark and noisy
    night = np.clip(255 * (night / 255.0) ** 2.2 + rng.normal(0, 3, night.shape), 0, 255).astype(np.uint8)
    return night, day, day_to_night, box


def test_refinement_recovers_a_parallax_shift_the_frame_homography_misses():
    night, day, h, box = _scene(parallax=(5.0, -4.0))
    aligned = align_object(night, day, h, box)
    assert aligned.score > 0.5
    assert aligned.shift_px == pytest.approx((5.0, -4.0), abs=1.0)
    x0, y0 = centred_window(164, 114, 64, 320, 240)
    night_patch, day_patch, inside = cut_pair(night, day, aligned.night_to_day, (x0, y0), 64)
    _, naive_patch, _ = cut_pair(night, day, np.linalg.inv(h), (x0, y0), 64)
    assert inside == 1.0
    sign_region = (slice(100 - y0, 128 - y0), slice(150 - x0, 178 - x0))
    face = np.zeros((28, 28), bool)
    cv2.circle(face.view(np.uint8), (14, 14), 11, 1, -1)

    def face_correlation(patch):  # how well the day patch's face lines up with the night sign's
        a = patch[sign_region][face].astype(float)
        b = night_patch[sign_region][face].astype(float)
        return np.corrcoef(a, b)[0, 1]

    assert face_correlation(day_patch) > 0.8
    assert face_correlation(naive_patch) < 0.5


def test_an_object_with_no_counterpart_in_the_day_frame_scores_low():
    night, day, h, box = _scene()
    rng = np.random.default_rng(5)
    unrelated = rng.integers(0, 255, day.shape, dtype=np.uint8)
    assert align_object(night, unrelated, h, box).score < 0.5


def test_cut_pair_reports_day_pixels_from_outside_the_frame():
    night, day, _, _ = _scene()
    far = np.array([[1.0, 0, 200.0], [0, 1, 0], [0, 0, 1]])  # night -> far right of the day frame
    _, _, inside = cut_pair(night, day, far, (100, 50), 64)
    assert 0.0 < inside < 1.0


def test_a_frame_homography_that_is_wrong_at_the_object_falls_back_to_its_local_similarity():
    night, day, h, box = _scene(parallax=(0.0, 0.0))
    # a homography fitted to another plane: right position at the object, strong shear around it
    c_day = np.linalg.inv(h) @ [164.0, 114.0, 1.0]
    px, py = c_day[:2] / c_day[2]
    shear = np.array([[1.0, 0.6, -0.6 * py], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # fixes (px, py)
    skewed = h @ shear
    aligned = align_object(night, day, skewed, box)
    assert aligned.model == "local_similarity"
    assert aligned.score > 0.5
    x0, y0 = centred_window(164, 114, 64, 320, 240)
    night_patch, day_patch, _ = cut_pair(night, day, aligned.night_to_day, (x0, y0), 64)
    region = (slice(100 - y0, 128 - y0), slice(150 - x0, 178 - x0))
    assert np.corrcoef(night_patch[region].ravel(), day_patch[region].ravel())[0, 1] > 0.8
