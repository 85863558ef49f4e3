"""Listing the raw layout and Cambridge Landmarks."""

import cv2
import numpy as np
import pandas as pd
import pytest

from night_pipeline.geometry import quaternion_to_rotation
from night_pipeline.ingestion import decode
from night_pipeline.ingestion.sources import (
    MALFORMED,
    cambridge_to_contract,
    list_cambridge,
    list_raw_layout,
)


def _frame(path, value=100, shape=(12, 16)):
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.full(shape, value, np.uint8))


def _metadata(rows):
    return pd.DataFrame(rows, columns=["frame_id", "camera", "file", "timestamp", "latitude", "longitude"])


def test_raw_layout_lists_frames_and_quarantines_listing_problems(tmp_path):
    for i in range(3):
        _frame(tmp_path / f"a/cam0/a_{i}.png")
    _frame(tmp_path / "a/cam0/orphan.png")
    meta = _metadata([
        ["a_0", "cam0", "a/cam0/a_0.png", "2020-01-01T00:00:00", 44.0, -96.0],
        ["a_1", "cam0", "a/cam0/a_1.png", "2020-01-01T00:00:01", float("nan"), -96.0],
        ["a_1", "cam0", "a/cam0/a_2.png", "2020-01-01T00:00:02", 44.0, -96.0],
        ["a_3", "cam0", "a/cam0/a_3.png", "2020-01-01T00:00:03", 44.0, -96.0],
    ])
    listing, rejected, coercions = list_raw_layout(pd.DataFrame({"traversal": ["a"], "condition": [None]}),
                                                   {"a": lambda: meta}, tmp_path)
    assert listing["frame_id"].tolist() == ["a_0", "a_1"]
    assert listing["condition"].isna().all()
    reasons = {r["path"]: r["reason"] for r in rejected}
    assert reasons == {"a/cam0/a_2.png": decode.DUPLICATE_ID, "a/cam0/a_3.png": decode.MISSING,
                       "a/cam0/orphan.png": decode.NO_ROW}
    assert np.isnan(listing["latitude"].iloc[1])  # kept; gps_valid is decided later
    assert coercions == []  # an empty value is missing, not coerced


def test_missing_required_column_names_file_and_column(tmp_path):
    meta = pd.DataFrame({"frame_id": ["a_0"], "camera": ["cam0"]})
    with pytest.raises(ValueError, match=r"a/metadata\.csv.*'file'"):
        list_raw_layout(pd.DataFrame({"traversal": ["a"], "condition": ["day"]}), {"a": meta}, tmp_path)


def test_traversal_without_metadata_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="without a metadata table"):
        list_raw_layout(pd.DataFrame({"traversal": ["a", "b"], "condition": ["day", "day"]}),
                        {"a": _metadata([])}, tmp_path)


def test_bad_condition_value_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="dusk"):
        list_raw_layout(pd.DataFrame({"traversal": ["a"], "condition": ["dusk"]}), {"a": _metadata([])},
                        tmp_path)


def test_cambridge_pose_is_conjugated_to_camera_to_world():
    # a camera at C looking along world +x: R_wc has columns right, down, forward
    r_wc = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    from night_pipeline.geometry import rotation_to_quaternion

    q_cw = rotation_to_quaternion(r_wc.T)  # what Cambridge writes (world -> camera)
    centre, q = cambridge_to_contract([1.0, 2.0, 3.0], q_cw)
    np.testing.assert_allclose(centre, [1, 2, 3])
    np.testing.assert_allclose(quaternion_to_rotation(q), r_wc, atol=1e-12)


def test_cambridge_listing(tmp_path):
    for seq, n in (("seq1", 2), ("seq2", 1)):
        for i in range(n):
            _frame(tmp_path / seq / f"frame{i:05d}.png")
    header = "Visual Landmark Dataset V1\nImageFile, Camera Position [X Y Z W P Q R]\n\n"
    (tmp_path / "dataset_train.txt").write_text(
        header + "seq1/frame00000.png 1.0 2.0 3.0 1.0 0.0 0.0 0.0\n"
        "seq1/frame00001.png 1.5 2.0 3.0 0.7071 0.7071 0.0 0.0\n"
        "seq1/frame00002.png 1.5 2.0 3.0 1 0 0 0\n"
        "seq1/frame00003.png 1.5 2.0 not-a-number 1 0 0 0\n")
    (tmp_path / "dataset_test.txt").write_text(header + "seq2/frame00000.png 0 0 0 1 0 0 0\n")
    listing, rejected, splits = list_cambridge(tmp_path)
    assert listing["frame_id"].tolist() == ["seq1_frame00000", "seq1_frame00001", "seq2_frame00000"]
    assert set(listing["condition"]) == {"day"}
    assert listing["latitude"].isna().all()
    assert splits == {"seq1": "train", "seq2": "test"}
    row = listing.iloc[1]
    np.testing.assert_allclose([row.qw, row.qx, row.qy, row.qz], [0.70711, -0.70711, 0, 0], atol=1e-4)
    assert sorted(r["reason"] for r in rejected) == [MALFORMED, decode.MISSING]


def test_cambridge_without_listing_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="dataset_train.txt"):
        list_cambridge(tmp_path)
