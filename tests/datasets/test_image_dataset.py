"""The OpenCV image dataset keeps depth and channels, and writes atomically."""

from __future__ import annotations

import numpy as np
import pytest
from kedro.io.core import DatasetError

from night_pipeline.datasets.image_dataset import OpenCVImageDataset


@pytest.mark.parametrize(
    ("ext", "dtype", "shape"),
    [(".png", np.uint16, (5, 7)), (".bmp", np.uint8, (5, 7, 3)), (".tif", np.uint16, (4, 6))],
)
def test_round_trip_keeps_depth_and_channels(tmp_path, ext, dtype, shape):
    data = np.random.default_rng(0).integers(0, np.iinfo(dtype).max, shape).astype(dtype)
    ds = OpenCVImageDataset(str(tmp_path / "sub" / f"img{ext}"))
    assert not ds.exists()
    ds.save(data)
    assert ds.exists()
    out = ds.load()
    assert out.dtype == dtype and (out == data).all()
    assert not list(tmp_path.rglob("*.tmp"))


def test_a_file_that_is_not_an_image_is_named(tmp_path):
    bad = tmp_path / "bad.png"
    bad.write_text("not a png")
    with pytest.raises(DatasetError, match="bad.png is not an image"):
        OpenCVImageDataset(str(bad)).load()
