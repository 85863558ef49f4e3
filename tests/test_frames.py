"""``read_frame``: one reader, bit depth and channels handled once."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from night_pipeline.frames import read_frame


@pytest.fixture
def frames(tmp_path):
    ramp = np.tile(np.arange(0, 256, 16, dtype=np.uint8), (4, 1))  # 4 x 16, 0..240
    paths = {
        "gray8": tmp_path / "g8.png",
        "gray16": tmp_path / "g16.png",
        "bgr": tmp_path / "bgr.png",
    }
    cv2.imwrite(str(paths["gray8"]), ramp)
    cv2.imwrite(str(paths["gray16"]), ramp.astype(np.uint16) * 257)  # the same ramp at 16 bits
    cv2.imwrite(str(paths["bgr"]), np.dstack([ramp, ramp, ramp]))
    return ramp, paths


def test_every_depth_and_channel_count_reads_as_the_same_8_bit_gray(frames):
    ramp, paths = frames
    for path in paths.values():
        np.testing.assert_array_equal(read_frame(path, "gray8"), ramp)
    assert read_frame(paths["gray16"]).dtype == np.uint16  # unchanged: as stored


def test_rgb01_scales_by_the_dtype_range(frames):
    ramp, paths = frames
    for name in ("gray8", "gray16", "bgr"):
        rgb = read_frame(paths[name], "rgb01")
        assert rgb.shape == (4, 16, 3) and rgb.dtype == np.float32
        np.testing.assert_allclose(rgb[..., 1], ramp / 255.0, atol=1e-6)


def test_an_unreadable_frame_and_an_unknown_mode_are_named(tmp_path, frames):
    (tmp_path / "broken.png").write_bytes(b"not a png")
    with pytest.raises(FileNotFoundError, match="broken.png' cannot be read"):
        read_frame(tmp_path / "broken.png")
    with pytest.raises(ValueError, match="mode must be one of"):
        read_frame(frames[1]["gray8"], "grey")
