"""A 16-bit frame among 8-bit ones: quarantined by ingestion as ``mixed_format`` naming it (the
masking study's channel statistics would have summed 0..65535 with 0..255 values unseen), and
a dataset whose frames are all 16-bit is one format, accepted whole."""

import cv2
import numpy as np
from tests.support import ingest, ingestion_params, raw_layout


def test_a_16_bit_frame_among_8_bit_ones_is_quarantined_by_name(tmp_path):
    traversals, tables = raw_layout(tmp_path, n=4, conditions=("day", "night"))
    deep = tables["t1"]["file"][3]
    grey = cv2.imread(str(tmp_path / deep), cv2.IMREAD_UNCHANGED)
    cv2.imwrite(str(tmp_path / deep), grey.astype(np.uint16) * 257)

    index, report = ingest(traversals, tables, ingestion_params(tmp_path, max_bad_fraction=0.2))

    assert set(index["bit_depth"]) == {8} and deep not in set(index["path"]) and len(index) == 7
    assert report["pixel_format"] == "gray 8-bit"
    assert report["rejected_frames"] == [
        {
            "traversal": "t1",
            "frame_id": "t1_003",
            "path": deep,
            "reason": "mixed_format",
            "detail": "gray 16-bit where 7 of the 8 frames are gray 8-bit (one format for the whole dataset)",
        }
    ]


def test_frames_all_16_bit_are_one_format(tmp_path):
    traversals, tables = raw_layout(tmp_path, n=3, conditions=("day", "night"))
    for table in tables.values():
        for rel in table["file"]:
            grey = cv2.imread(str(tmp_path / rel), cv2.IMREAD_UNCHANGED)
            cv2.imwrite(str(tmp_path / rel), grey.astype(np.uint16) * 257)
    index, report = ingest(traversals, tables, ingestion_params(tmp_path))
    assert report["rejected"] == 0 and len(index) == 6 and report["pixel_format"] == "gray 16-bit"
