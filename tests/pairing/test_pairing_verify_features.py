"""Pairing's verification with a feature configuration of ``mapping.features``: ALIKED + LightGlue
verifies pairs that ORB on CLAHE frames cannot — a constructed facade of repeated tiles, and the
real Aachen night frame against the day frames of its shop front (``../shared/realdata``)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from tests.conftest import (
    INTRINSICS,
    TEXEL_M,
    WALL_ORIGIN,
    WALL_Y,
    load_parameters,
    pose_at,
    render,
    wall_texture,
)
from tests.support import REALDATA, require_realdata

from night_pipeline.frames import read_frame
from night_pipeline.pairing.pairing import PairingConfig
from night_pipeline.pairing.verify import (
    ORB_CLAHE,
    ConfFeatures,
    verification_conf,
    verification_features,
    verify_pair,
)

BASE = load_parameters("base")["pairing"]  # conf/base's pairing: 3,000 ORB keypoints, ratio 0.85
ORB = {k: BASE[k] for k in ("n_features", "max_side", "clahe_clip", "clahe_tiles")}
CHECK = {"ratio": BASE["ratio"], "ransac_px": BASE["ransac_px"], "method": BASE["ransac_method"]}
MIN_INLIERS = BASE["min_inliers"]  # 12: fewer, and pairing keeps the candidate unverified
ALIKED_512 = {"base": "aliked_lightglue", "max_keypoints": 512}


def _verify(night, day, features):
    return verify_pair(
        verification_features(night, features, **ORB), verification_features(day, features, **ORB), **CHECK
    )


def _texture_to_image(centre, rotation_wc):
    """The homography of render(): texture pixels to the view's OpenCV pixels."""
    R_cw, K = rotation_wc.T, INTRINSICS.matrix
    origin = np.array([WALL_ORIGIN[0], WALL_Y, WALL_ORIGIN[1]])
    H = K @ np.stack([R_cw @ [TEXEL_M, 0, 0], R_cw @ [0, 0, -TEXEL_M], R_cw @ (origin - centre)], axis=1)
    return np.array([[1, 0, -0.5], [0, 1, -0.5], [0, 0, 1.0]]) @ H


def test_a_learned_configuration_verifies_a_repeated_facade_that_orb_cannot():
    """A facade of one 0.48 m tile repeated, with 25 discs of its own: ORB's descriptors cannot
    tell the tile's copies apart, so its ratio-tested matches land on other copies and RANSAC
    finds 9 inliers; LightGlue matches by the context of the whole image (389 inliers) and its
    homography is the one the geometry gives."""
    tile = wall_texture(0)[:24, :24]
    texture = np.tile(tile, (26, 59))[:600, :1400].copy()
    rng = np.random.default_rng(3)
    for _ in range(25):
        x, y = int(rng.integers(0, 1380)), int(rng.integers(0, 580))
        cv2.circle(texture, (x, y), int(rng.integers(3, 12)), int(rng.integers(0, 255)), -1)
    day_pose, night_pose = pose_at(3.0), pose_at(3.3, heading_deg=93.0)
    day = render(texture, *day_pose)
    night = render(texture, *night_pose).astype(np.float32) * 0.5  # half the light, a little noise
    night = np.clip(night + np.random.default_rng(1).normal(0, 2, night.shape), 0, 255).astype(np.uint8)

    orb = _verify(night, day, ORB_CLAHE)
    assert orb.matches > 800 and orb.inliers < MIN_INLIERS, orb  # many matches, few consistent
    learned = _verify(night, day, ALIKED_512)
    assert learned.inliers >= 300 and learned.inliers > 20 * max(orb.inliers, 1), learned
    truth = _texture_to_image(*night_pose) @ np.linalg.inv(_texture_to_image(*day_pose))
    grid = np.array([[[40.0, 40.0], [280.0, 40.0], [160.0, 120.0], [40.0, 200.0], [280.0, 200.0]]])
    np.testing.assert_allclose(
        cv2.perspectiveTransform(grid, learned.homography), cv2.perspectiveTransform(grid, truth), atol=1.5
    )


AACHEN = REALDATA / "aachen_sample"


def test_on_the_real_aachen_night_frame_the_learned_configuration_verifies_what_orb_cannot():
    """The Aachen night frame against its three day frames (1600 px, real lamps): ORB on CLAHE
    frames (conf/base's pairing) finds 9 / 7 / 9 homography inliers, below pairing's 12, so none
    verifies; ALIKED + LightGlue (the named configuration, 1,024 keypoints at 1,024 px) 74 / 156 /
    216 — every pair verified, about 18 times ORB's count."""
    require_realdata(AACHEN)
    night = read_frame(AACHEN / "query.jpg")
    days = [read_frame(AACHEN / f"ref{i}.jpg") for i in range(3)]
    orb = [_verify(night, d, ORB_CLAHE).inliers for d in days]
    learned = [_verify(night, d, "aliked_lightglue").inliers for d in days]
    assert max(orb) < MIN_INLIERS, orb
    assert min(learned) >= 60 and sorted(learned) == learned, learned  # ref2 shares the most view
    assert sum(learned) >= 10 * sum(orb), (learned, orb)


def test_the_verification_features_are_named_and_checked():
    assert verification_conf(None) == verification_conf(ORB_CLAHE) == ORB_CLAHE
    assert verification_conf("aliked_lightglue")["matcher"]["name"] == "lightglue"
    with pytest.raises(ValueError, match=r"pairing.verify.features: .*unknown feature configuration 'surf'"):
        verification_conf("surf")
    with pytest.raises(ValueError, match="unknown feature configuration 'surf'"):
        PairingConfig.from_params({"verify": {"features": "surf"}})
    assert PairingConfig.from_params({"n_features": 500}).verify_features == ORB_CLAHE  # the default
    config = PairingConfig.from_params({"verify": {"features": ALIKED_512}})
    assert config.verify_features == ALIKED_512
    # the learned features keep the frame's pixels; their scale is the extractor's working image
    frame = np.zeros((1200, 2048), np.uint8)
    cv2.circle(frame, (1000, 600), 300, 200, -1)
    f = verification_features(frame, "aliked_lightglue")
    assert isinstance(f, ConfFeatures) and (f.width, f.height, f.scale) == (2048, 1200, 0.5)
    assert f.points[:, 0].max() > 1100  # frame pixels, not the 1024-px working image's
    orb = verification_features(frame, ORB_CLAHE, **ORB)
    with pytest.raises(ValueError, match="ORB features cannot be matched"):
        verify_pair(f, orb)
