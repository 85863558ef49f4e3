import cv2
import numpy as np
import pytest
from skimage.exposure import match_histograms

from night_pipeline.translation import Clahe, GammaClahe, HistogramMatching, build_translator, load_translator
from night_pipeline.translation.gamma_clahe import gamma_lut


def test_histogram_matching_recovers_a_known_tone_curve():
    rng = np.random.default_rng(0)
    day = (rng.integers(0, 128, size=(3, 20, 20)) * 2).astype(np.uint8)  # even levels
    night = day // 2
    t = HistogramMatching()
    table = t.fit(night, day)
    assert np.array_equal(t.convert(night), day)
    assert table["train_mae_after"].iloc[0] == 0 < table["train_mae_before"].iloc[0]
    # levels never seen at night are interpolated monotonically
    assert np.all(np.diff(t.lut[0].astype(int)) >= 0)


def test_histogram_matching_on_one_pair_equals_skimage():
    rng = np.random.default_rng(1)
    night = rng.gamma(2.0, 15.0, size=(40, 40)).clip(0, 255).astype(np.uint8)
    day = rng.normal(130, 30, size=(40, 40)).clip(0, 255).astype(np.uint8)
    t = HistogramMatching()
    t.fit([night], [day])
    expected = np.rint(match_histograms(night, day)).astype(np.uint8)
    assert np.abs(t.convert([night])[0].astype(int) - expected).max() <= 1


def test_histogram_matching_least_squares_mode():
    day = np.array([[[10, 20], [30, 40]]], np.uint8)
    night = np.array([[[1, 1], [2, 2]]], np.uint8)
    t = HistogramMatching({"fit_mode": "least_squares"})
    t.fit(night, day)
    assert t.convert(night)[0].tolist() == [[15, 15], [35, 35]]


def test_histogram_matching_rgb_and_save_load(tmp_path):
    rng = np.random.default_rng(2)
    day = rng.integers(0, 256, size=(2, 8, 8, 3)).astype(np.uint8)
    night = (day // 3).astype(np.uint8)
    t = build_translator("histogram_matching")
    t.fit(night, day)
    t.save(tmp_path / "h")
    loaded = load_translator(tmp_path / "h")
    assert np.array_equal(loaded.convert(night), t.convert(night))
    assert t.convert(night).shape == night.shape


def test_clahe_equals_opencv_and_raises_contrast(tmp_path):
    x = np.tile(np.linspace(40, 60, 64).astype(np.uint8), (64, 1))
    t = Clahe({"clip_limit": 3.0, "tile_grid_size": [4, 4]})
    out = t.convert(x[None])[0]
    assert np.array_equal(out, cv2.createCLAHE(clipLimit=3.0, tileGridSize=(4, 4)).apply(x))
    assert out.std() > 1.2 * x.std()
    assert np.corrcoef(out[32], x[32])[0, 1] > 0.9  # a ramp stays (nearly) a ramp
    flat = np.full((1, 32, 32), 77, np.uint8)
    assert len(np.unique(t.convert(flat))) == 1
    rgb = np.stack([x, x, x], axis=2)[None]
    assert t.convert(rgb).shape == rgb.shape
    t.save(tmp_path / "c")
    assert np.array_equal(load_translator(tmp_path / "c").convert(x[None]), out[None])


def test_gamma_then_clahe():
    assert gamma_lut(0.5)[64] == 128 and gamma_lut(0.5)[0] == 0 and gamma_lut(0.5)[255] == 255
    x = np.tile(np.linspace(0, 60, 64).astype(np.uint8), (64, 1))[None]
    identity = GammaClahe({"gamma": 1.0, "clip_limit": 2.0})
    assert np.array_equal(identity.convert(x), Clahe({"clip_limit": 2.0}).convert(x))
    bright = GammaClahe({"gamma": 0.5}).convert(x)
    expected = cv2.createCLAHE(clipLimit=2.0, tileGridSize=(8, 8)).apply(gamma_lut(0.5)[x[0]])
    assert np.array_equal(bright[0], expected)
    with pytest.raises(ValueError, match="gamma"):
        GammaClahe({"gamma": 0})


def test_gamma_clahe_save_load(tmp_path):
    t = build_translator("gamma_clahe", {"gamma": 0.7, "clip_limit": 3.0})
    t.save(tmp_path / "g")
    loaded = load_translator(tmp_path / "g")
    x = np.tile(np.linspace(0, 90, 32).astype(np.uint8), (32, 1))[None]
    assert isinstance(loaded, GammaClahe) and loaded.params == t.params
    assert np.array_equal(loaded.convert(x), t.convert(x))
