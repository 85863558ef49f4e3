"""A very elongated frame (16 x 20000 px): every side at least ``ingestion.min_side``, so
ingestion accepts it, and pairing's working image keeps a 16-pixel shorter side (scaled so its
longer side fitted ``max_side`` it became 1 x 640, and ORB failed inside OpenCV's resize with an
assertion naming no frame)."""

import numpy as np
from tests.support import ingest, ingestion_params, raw_layout

from night_pipeline.frames import read_frame
from night_pipeline.pairing.features import extract, normalise
from night_pipeline.pairing.retrieval import global_descriptor


def test_a_16_by_20000_frame_is_ingested_and_paired_without_an_opencv_assertion(tmp_path):
    import cv2

    traversals, tables = raw_layout(tmp_path, n=2, conditions=("day", "night"))
    strip = np.random.default_rng(0).integers(0, 255, (16, 20000), dtype=np.uint8)
    for table in tables.values():  # one camera, one size
        for rel in table["file"]:
            cv2.imwrite(str(tmp_path / rel), strip)
    index, report = ingest(traversals, tables, ingestion_params(tmp_path, max_bad_fraction=0.0))
    assert report["rejected"] == 0 and report["traversals"]["t1"]["sizes"] == ["20000x16"]

    frame = read_frame(tmp_path / index.loc[index["traversal"] == "t1", "path"].iloc[0])
    work, scale = normalise(frame, max_side=640)
    assert work.shape == (16, 20000) and scale == 1.0
    assert extract(frame).points.shape[1] == 2  # no error (and no keypoint in 16 rows)
    assert global_descriptor(frame).shape == global_descriptor(strip[:, :640]).shape
    tall = normalise(np.zeros((40000, 32), np.uint8), max_side=640)  # scaled, the short side kept at 16
    assert tall[0].shape == (20000, 16) and tall[1] == 0.5
