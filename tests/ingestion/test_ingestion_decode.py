"""Decoding, measuring and the quarantine reasons of single frames."""

import cv2
import numpy as np
import pytest

from night_pipeline.ingestion import decode
from night_pipeline.ingestion.decode import FrameError, inspect_frame


def _write(path, img, ext):
    ok, buf = cv2.imencode(ext, img)
    assert ok
    path.write_bytes(buf.tobytes())
    return path


def _pattern(h=24, w=32, dtype=np.uint8, channels=1):
    rng = np.random.default_rng(0)
    top = np.iinfo(dtype).max
    img = rng.integers(0, top, size=(h, w) if channels == 1 else (h, w, channels), dtype=np.int64)
    return img.astype(dtype)


@pytest.mark.parametrize("ext", [".png", ".jpg", ".bmp", ".tif"])
def test_every_format_decodes_with_its_size(tmp_path, ext):
    img = _pattern()
    stats = inspect_frame(_write(tmp_path / f"f{ext}", img, ext))
    assert (stats.width, stats.height, stats.channels, stats.bit_depth) == (32, 24, 1, 8)
    assert 0.3 < stats.mean_luminance < 0.7
    assert len(stats.content_hash) == 64


@pytest.mark.parametrize("ext", [".png", ".tif"])
def test_sixteen_bit_luminance_is_scaled_to_unit_range(tmp_path, ext):
    img = np.full((16, 20), 65535 // 4, np.uint16)
    stats = inspect_frame(_write(tmp_path / f"f{ext}", img, ext))
    assert stats.bit_depth == 16
    assert stats.mean_luminance == pytest.approx(0.25, abs=1e-3)


def test_colour_frame_has_three_channels_and_bgr_luminance(tmp_path):
    img = np.zeros((16, 20, 3), np.uint8)
    img[..., 2] = 255  # pure red in BGR
    stats = inspect_frame(_write(tmp_path / "c.png", img, ".png"))
    assert stats.channels == 3
    assert stats.mean_luminance == pytest.approx(0.299, abs=0.01)


def test_sharpness_is_higher_for_a_sharper_image(tmp_path):
    img = _pattern(64, 64)
    blurred = cv2.GaussianBlur(img, (9, 9), 3)
    sharp = inspect_frame(_write(tmp_path / "a.png", img, ".png")).sharpness
    soft = inspect_frame(_write(tmp_path / "b.png", blurred, ".png")).sharpness
    assert sharp > 5 * soft


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_statistics_are_those_of_the_unit_range_image_whatever_the_depth(dtype):
    img = _pattern(40, 56, dtype)
    unit = img.astype(np.float64) / np.iinfo(dtype).max
    lap = cv2.filter2D(unit, -1, np.array([[0, 1, 0], [1, -4, 1], [0, 1, 0]], np.float64),
                       borderType=cv2.BORDER_REFLECT_101)
    stats = decode.measure(img, "h")
    assert stats.mean_luminance == pytest.approx(unit.mean(), rel=1e-6)
    assert stats.sharpness == pytest.approx(lap.var(), rel=1e-5)


def test_hash_is_of_the_file_bytes(tmp_path):
    import hashlib

    path = _write(tmp_path / "a.png", _pattern(), ".png")
    assert inspect_frame(path).content_hash == hashlib.sha256(path.read_bytes()).hexdigest()


def _reason(path):
    with pytest.raises(FrameError) as info:
        inspect_frame(path)
    return info.value.reason


def test_zero_byte_file(tmp_path):
    (tmp_path / "z.png").write_bytes(b"")
    assert _reason(tmp_path / "z.png") == decode.EMPTY


@pytest.mark.parametrize("ext", [".png", ".jpg", ".bmp"])
def test_truncated_image(tmp_path, ext):
    path = _write(tmp_path / f"t{ext}", _pattern(64, 64), ext)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    assert _reason(path) == decode.TRUNCATED


def test_text_file_named_png(tmp_path):
    (tmp_path / "text.png").write_text("this is not an image\n")
    assert _reason(tmp_path / "text.png") == decode.UNDECODABLE


def test_png_with_corrupt_data_is_undecodable(tmp_path):
    path = _write(tmp_path / "c.png", _pattern(64, 64), ".png")
    data = bytearray(path.read_bytes())
    data[40:200] = bytes(160)  # destroy the IDAT stream, keep the end marker
    path.write_bytes(bytes(data))
    assert _reason(path) in (decode.UNDECODABLE,)


def test_unreadable_file(tmp_path):
    (tmp_path / "dir.png").mkdir()  # a path that exists but cannot be read as a file
    assert _reason(tmp_path / "dir.png") == decode.UNREADABLE


def test_missing_file(tmp_path):
    assert _reason(tmp_path / "nope.png") == decode.MISSING
