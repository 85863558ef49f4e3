import pytest

from night_pipeline.ingestion.condition import classify_condition


def test_dark_traversal_is_night_and_bright_is_day():
    assert classify_condition([0.1, 0.12, 0.9], 0.25) == ("night", pytest.approx(0.12))
    assert classify_condition([0.4, 0.5, 0.05], 0.25)[0] == "day"


def test_no_frames_is_an_error():
    with pytest.raises(ValueError, match="no decodable frame"):
        classify_condition([float("nan")], 0.25)
