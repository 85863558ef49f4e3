"""ORB verification and the global descriptor on images built here."""

import cv2
import numpy as np

from night_pipeline.pairing.features import extract, normalise, to_gray8
from night_pipeline.pairing.retrieval import global_descriptor, top_k
from night_pipeline.pairing.verify import verify_pair


def _scene(seed, h=240, w=320):
    rng = np.random.default_rng(seed)
    img = np.full((h, w), 90, np.uint8)
    for _ in range(60):
        x, y = rng.integers(0, w - 30), rng.integers(0, h - 30)
        cv2.rectangle(img, (int(x), int(y)), (int(x + rng.integers(5, 30)), int(y + rng.integers(5, 30))),
                      int(rng.integers(0, 255)), -1)
    return cv2.GaussianBlur(img, (3, 3), 0)


def _night(img, seed=0):
    rng = np.random.default_rng(seed)
    dark = img.astype(np.float32) * 0.25 + rng.normal(0, 2, img.shape)
    return np.clip(dark, 0, 255).astype(np.uint8)


H_TRUE = np.array([[1.02, 0.01, 6.0], [-0.01, 1.02, -4.0], [0.0, 0.0, 1.0]])


def test_verification_recovers_the_day_to_night_homography():
    day = _scene(1)
    night = _night(cv2.warpPerspective(day, H_TRUE, (day.shape[1], day.shape[0])))
    v = verify_pair(extract(night, n_features=1000), extract(day, n_features=1000))
    assert v.inliers >= 40
    pts = np.array([[[100.0, 100.0], [200.0, 150.0]]])
    np.testing.assert_allclose(cv2.perspectiveTransform(pts, v.homography),
                               cv2.perspectiveTransform(pts, H_TRUE), atol=2.0)


def test_unrelated_images_do_not_verify():
    v = verify_pair(extract(_night(_scene(1))), extract(_scene(2)))
    assert v.inliers < 12


def test_homography_refers_to_original_pixels_when_frames_are_scaled_down():
    day = _scene(3, 480, 640)
    night = _night(cv2.warpPerspective(day, H_TRUE, (640, 480)))
    v = verify_pair(extract(night, max_side=320), extract(day, max_side=320))
    assert v.inliers >= 20
    pts = np.array([[[100.0, 100.0], [500.0, 400.0], [320.0, 240.0]]])
    np.testing.assert_allclose(cv2.perspectiveTransform(pts, v.homography),
                               cv2.perspectiveTransform(pts, H_TRUE), atol=6.0)  # ~1.5 working px


def test_sixteen_bit_and_colour_frames_are_normalised_to_8_bit_gray():
    img16 = (_scene(4).astype(np.uint16) * 257)
    colour = cv2.cvtColor(_scene(4), cv2.COLOR_GRAY2BGR)
    np.testing.assert_array_equal(to_gray8(img16), _scene(4))
    np.testing.assert_array_equal(to_gray8(colour), _scene(4))
    work, scale = normalise(img16, max_side=160)
    assert work.dtype == np.uint8 and work.shape == (120, 160) and scale == 0.5


def test_global_descriptor_retrieves_the_dark_version_of_a_frame():
    days = [_scene(s) for s in range(8)]
    database = np.stack([global_descriptor(d) for d in days])
    for s in (2, 5):
        idx, sims = top_k(global_descriptor(_night(days[s], seed=s)), database, 3)
        assert idx[0] == s and sims[0] > sims[1]
