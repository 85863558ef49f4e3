"""``ingestion.min_side`` below the floor the later stages need (16 px): refused before any frame
is read, naming the parameter and why (``min_side=1`` let 1x1 frames through ingestion, and
pairing failed inside OpenCV's resize with an assertion naming neither frame nor parameter)."""

import cv2
import numpy as np
import pytest
from tests.support import ingest, ingestion_params, raw_layout

from night_pipeline.checks import ParameterError
from night_pipeline.ingestion.config import IngestionConfig
from night_pipeline.ingestion.decode import MIN_SIDE_FLOOR
from night_pipeline.pairing.features import extract


def test_min_side_of_one_with_one_pixel_frames_is_refused_naming_the_parameter(tmp_path):
    traversals, tables = raw_layout(tmp_path, n=2, conditions=("day", "night"))
    for rel in tables["t1"]["file"]:
        cv2.imwrite(str(tmp_path / rel), np.full((1, 1), 30, np.uint8))
    with pytest.raises(
        ParameterError, match=r"ingestion.min_side must be an integer >= 16, got 1: pairing's ORB"
    ):
        ingest(traversals, tables, ingestion_params(tmp_path, min_side=1))


@pytest.mark.parametrize(("min_side", "accepted"), [(15, False), (16, True), (24, True)])
def test_the_floor_is_sixteen(min_side, accepted):
    params = {"raw_root": "/data/raw", "min_side": min_side}
    if accepted:
        assert IngestionConfig.from_params(params).min_side == min_side
    else:
        with pytest.raises(
            ParameterError, match=f"ingestion.min_side must be an integer >= 16, got {min_side}"
        ):
            IngestionConfig.from_params(params)


def test_the_floor_is_what_pairing_needs():
    """Why a floor: pairing's ORB fails on a 1-pixel frame (OpenCV's resize assertion); a frame of
    the floor's side goes through without an error (with no keypoint: its 8-pixel borders meet)."""
    rng = np.random.default_rng(0)
    with pytest.raises(cv2.error, match="resize"):
        extract(rng.integers(0, 255, (1, 1), dtype=np.uint8))
    floor = extract(rng.integers(0, 255, (MIN_SIDE_FLOOR, MIN_SIDE_FLOOR), dtype=np.uint8))
    assert floor.points.shape == (0, 2)
