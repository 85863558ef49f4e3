"""Dynamic masks, masked standardisation, the study's bins."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from night_pipeline.annotation.masks import encode_rle
from night_pipeline.masking.masks import (
    ChannelStatistics,
    decode_rle,
    dynamic_mask,
    fraction_bin,
    fraction_histogram,
    mask_iou,
    masked_standardise,
)


def _instances(*items):
    rows = []
    for cls, (y0, y1, x0, x1) in items:
        m = np.zeros((40, 60), bool)
        m[y0:y1, x0:x1] = True
        rows.append({"class": cls, "rle": encode_rle(m)["counts"]})
    return pd.DataFrame(rows)


def test_mask_is_the_union_of_the_dynamic_classes_only():
    inst = _instances(("car", (0, 10, 0, 10)), ("person", (5, 15, 5, 15)), ("traffic_sign", (30, 35, 50, 55)))
    mask, counts = dynamic_mask(inst, 40, 60, ["car", "person", "bicycle"])
    assert mask.sum() == 100 + 100 - 25
    assert not mask[30:35, 50:55].any()
    assert counts == {"car": 1, "person": 1}


def test_dilation_grows_the_mask_by_the_given_radius():
    inst = _instances(("car", (20, 21, 30, 31)))
    mask, _ = dynamic_mask(inst, 40, 60, ["car"], dilation_px=2)
    ys, xs = np.nonzero(mask)
    assert (ys.min(), ys.max(), xs.min(), xs.max()) == (18, 22, 28, 32)


def test_rle_round_trip():
    rng = np.random.default_rng(0)
    m = rng.random((33, 47)) > 0.6
    assert (decode_rle(encode_rle(m)["counts"], 33, 47) == m).all()


def test_masked_standardisation_zeroes_masked_pixels_and_standardises_the_rest():
    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, (20, 30, 3)).astype(np.uint8)
    mask = np.zeros((20, 30), bool)
    mask[5:9, 10:20] = True
    mean, std = [100.0, 120.0, 90.0], [50.0, 40.0, 30.0]
    out = masked_standardise(img, mask, mean, std)
    assert out.dtype == np.float32 and out.shape == (20, 30, 3)
    assert (out[mask] == 0).all()
    expected = (img.astype(np.float32) - mean) / std
    assert np.allclose(out[~mask], expected[~mask])
    assert np.allclose(masked_standardise(img, None, mean, std), expected)
    with pytest.raises(ValueError, match="mask of shape"):
        masked_standardise(img, mask[:10], mean, std)


def test_channel_statistics_equal_the_whole_dataset_moments():
    rng = np.random.default_rng(2)
    frames = [rng.integers(0, 256, (8, 9)).astype(np.uint8) for _ in range(5)]
    stats = ChannelStatistics()
    for f in frames:
        stats.add(f)
    result = stats.result()
    allpix = np.stack(frames).astype(float)
    assert result["mean"][0] == pytest.approx(allpix.mean())
    assert result["std"][0] == pytest.approx(allpix.std())
    with pytest.raises(ValueError, match="channels"):
        stats.add(np.zeros((8, 9, 3)))


def test_bins_follow_the_study():
    assert [fraction_bin(f) for f in (0.0, 0.049, 0.05, 0.2, 0.35, 1.0)] == [
        "0-5%", "0-5%", "5-15%", "15-35%", ">35%", ">35%"]
    assert fraction_histogram([0.01, 0.02, 0.1, 0.5]) == {"0-5%": 2, "5-15%": 1, "15-35%": 0, ">35%": 1}
    with pytest.raises(ValueError):
        fraction_bin(1.5)


def test_iou():
    a = np.zeros((4, 4), bool)
    b = np.zeros((4, 4), bool)
    assert np.isnan(mask_iou(a, b))
    a[:2] = True
    b[1:3] = True
    assert mask_iou(a, b) == pytest.approx(4 / 12)
