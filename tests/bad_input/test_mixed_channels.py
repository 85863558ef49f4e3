"""An RGBA and a grey frame among RGB frames: quarantined by ingestion as ``mixed_format``, each
named with its format and the dataset's (they used to pass ingestion and fail in masking with
"frame has 4 channels, earlier frames had 3", no frame named), and the report says the one
format every accepted frame has."""

import logging

import cv2
import numpy as np
import pytest
from tests.support import ingest, ingestion_params, raw_layout

from night_pipeline.ingestion.index import TooManyBadFrames


def _colour(tmp_path, tables):
    """Every frame rewritten as an 8-bit BGR frame (raw_layout writes grey ones)."""
    for table in tables.values():
        for rel in table["file"]:
            grey = cv2.imread(str(tmp_path / rel), cv2.IMREAD_UNCHANGED)
            cv2.imwrite(str(tmp_path / rel), np.dstack([grey, grey // 2, grey // 3]))


def test_an_rgba_and_a_grey_frame_among_rgb_ones_are_quarantined_by_name(tmp_path, caplog):
    traversals, tables = raw_layout(tmp_path, n=4, conditions=("day", "night"))
    _colour(tmp_path, tables)
    rgba, grey = tables["t0"]["file"][1], tables["t1"]["file"][2]
    bgr = cv2.imread(str(tmp_path / rgba))
    cv2.imwrite(str(tmp_path / rgba), np.dstack([bgr, np.full(bgr.shape[:2], 255, np.uint8)]))
    cv2.imwrite(str(tmp_path / grey), cv2.cvtColor(cv2.imread(str(tmp_path / grey)), cv2.COLOR_BGR2GRAY))

    with caplog.at_level(logging.WARNING, logger="night_pipeline.pipelines.ingestion.nodes"):
        index, report = ingest(traversals, tables, ingestion_params(tmp_path, max_bad_fraction=0.25))

    assert set(index["channels"]) == {3} and len(index) == 6
    assert rgba not in set(index["path"]) and grey not in set(index["path"])
    assert report["reasons"] == {"mixed_format": 2} and report["pixel_format"] == "RGB 8-bit"
    details = {r["path"]: r["detail"] for r in report["rejected_frames"]}
    assert details == {
        rgba: "RGBA 8-bit where 6 of the 8 frames are RGB 8-bit (one format for the whole dataset)",
        grey: "gray 8-bit where 6 of the 8 frames are RGB 8-bit (one format for the whole dataset)",
    }
    assert "2 of 8 frames quarantined (mixed_format: 2)" in caplog.text
    assert rgba in caplog.text and grey in caplog.text


def test_too_many_mixed_frames_stop_ingestion_naming_them(tmp_path):
    traversals, tables = raw_layout(tmp_path, n=4, conditions=("day", "night"))
    _colour(tmp_path, tables)
    rgba = tables["t1"]["file"][0]
    bgr = cv2.imread(str(tmp_path / rgba))
    cv2.imwrite(str(tmp_path / rgba), np.dstack([bgr, np.full(bgr.shape[:2], 255, np.uint8)]))
    with pytest.raises(TooManyBadFrames) as err:
        ingest(traversals, tables, ingestion_params(tmp_path, max_bad_fraction=0.1))
    assert "mixed_format: 1" in str(err.value)
    assert f"{rgba}: mixed_format (RGBA 8-bit where 7 of the 8 frames are RGB 8-bit" in str(err.value)
