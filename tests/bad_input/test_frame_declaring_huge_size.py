"""A small file whose header declares a huge image: quarantined from the header, before any
decoding, with its declared size."""

import struct
import zlib

import cv2
import numpy as np
import pytest
from tests.support import ingest, ingestion_params, raw_layout

from night_pipeline.ingestion import decode


def _png_declaring(width: int, height: int) -> bytes:
    """A whole, valid-looking PNG (1x1 pixels) whose IHDR claims ``width x height``."""
    data = bytearray(cv2.imencode(".png", np.zeros((1, 1), np.uint8))[1].tobytes())
    data[16:24] = struct.pack(">II", width, height)
    data[29:33] = struct.pack(">I", zlib.crc32(bytes(data[12:29])))
    return bytes(data)


def test_png_header_of_400_megapixels_is_quarantined_without_decoding(tmp_path, monkeypatch):
    root = tmp_path / "raw"
    traversals, tables = raw_layout(root, n=6)
    (root / tables["t1"].loc[2, "file"]).write_bytes(_png_declaring(20000, 20000))
    decoded = []
    real = cv2.imdecode
    monkeypatch.setattr(
        decode.cv2, "imdecode", lambda buf, flags: decoded.append(len(buf)) or real(buf, flags)
    )
    _, report = ingest(traversals, tables, ingestion_params(root))
    (bad,) = report["rejected_frames"]
    assert bad["reason"] == decode.TOO_LARGE and bad["frame_id"] == "t1_002"
    assert "20000x20000 = 400,000,000 pixels" in bad["detail"] and "ingestion.max_pixels" in bad["detail"]
    assert len(decoded) == 11  # every other frame, not this one


@pytest.mark.parametrize("ext", [".jpg", ".bmp", ".tif"])
def test_other_formats_are_limited_from_their_header_too(tmp_path, ext):
    path = tmp_path / f"f{ext}"
    cv2.imwrite(str(path), np.zeros((40, 50), np.uint8))
    with pytest.raises(decode.FrameError, match=r"declares 50x40 = 2,000 pixels"):
        decode.inspect_frame(path, max_pixels=1999)
    assert decode.inspect_frame(path, max_pixels=2000).width == 50
