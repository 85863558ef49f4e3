"""Night frames of 1x1 pixels: quarantined as ``too_small`` by ingestion (they used to reach
pairing and fail inside OpenCV's resize), and with every night frame gone the run stops with
the reasons in the message."""

import cv2
import numpy as np
import pytest
from tests.support import ingest, ingestion_params, raw_layout

from night_pipeline.ingestion.index import TooManyBadFrames


def test_one_pixel_frames_stop_ingestion_with_their_reason(tmp_path):
    traversals, tables = raw_layout(tmp_path, n=4, conditions=("day", "night"))
    for rel in tables["t1"]["file"]:
        cv2.imwrite(str(tmp_path / rel), np.full((1, 1), 30, np.uint8))
    with pytest.raises(TooManyBadFrames) as err:
        ingest(traversals, tables, ingestion_params(tmp_path, max_bad_fraction=0.2))
    message = str(err.value)
    assert "4 of 8 frames" in message and "too_small: 4" in message
    assert "t1/cam0/t1_000.png: too_small (1x1, a side below ingestion.min_side=16)" in message


def test_min_side_is_a_parameter(tmp_path):
    traversals, tables = raw_layout(tmp_path, n=2)
    with pytest.raises(
        TooManyBadFrames, match=r"(?s)too_small: 4.*32x24, a side below ingestion.min_side=25"
    ):
        ingest(traversals, tables, ingestion_params(tmp_path, min_side=25, max_bad_fraction=1.0))
    _, report = ingest(traversals, tables, ingestion_params(tmp_path, min_side=24))
    assert report["rejected"] == 0
