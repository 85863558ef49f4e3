"""Node-level tests of the ``ingestion`` pipeline on tiny raw layouts built here."""

import shutil
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from tests.support import REALDATA, ingest, require_realdata
from tests.support import frame_image as _img
from tests.support import ingestion_params as _params
from tests.support import raw_layout as _raw_layout

from night_pipeline.ingestion import decode
from night_pipeline.ingestion.index import FRAME_INDEX_COLUMNS, TooManyBadFrames
from night_pipeline.pipelines.ingestion.nodes import list_frames


def _run(traversals, tables, params, cameras=None):
    return ingest(traversals, tables, params, cameras)


def _break_everything(root, tables):
    t0 = tables["t0"]
    (root / t0.at[0, "file"]).write_bytes(b"")                                   # zero-byte
    data = (root / t0.at[1, "file"]).read_bytes()
    (root / t0.at[1, "file"]).write_bytes(data[: len(data) // 2])                # truncated
    (root / t0.at[2, "file"]).write_text("not an image")                         # text named .png
    (root / t0.at[3, "file"]).unlink()
    (root / t0.at[3, "file"]).mkdir()                                             # unreadable
    cv2.imwrite(str(root / t0.at[4, "file"]), _img(200, (20, 32)))                # different size
    t0.at[5, "latitude"] = np.nan                                                 # NaN GPS: kept
    tables["t0"] = pd.concat([t0, t0.iloc[[6]]], ignore_index=True)               # duplicate id
    extra = t0.iloc[[7]].copy()
    extra["frame_id"], extra["file"] = "t0_999", "t0/cam0/t0_999.png"
    tables["t0"] = pd.concat([tables["t0"], extra], ignore_index=True)            # row without frame
    cv2.imwrite(str(root / "t0/cam0/stray.png"), _img(200))                      # frame without row


def test_every_broken_input_is_quarantined_with_its_reason(tmp_path):
    traversals, tables = _raw_layout(tmp_path, n=10)
    _break_everything(tmp_path, tables)
    index, report = _run(traversals, tables, _params(tmp_path))
    reasons = {r["path"].rsplit("/", 1)[-1]: r["reason"] for r in report["rejected_frames"]}
    assert reasons == {
        "t0_000.png": decode.EMPTY, "t0_001.png": decode.TRUNCATED, "t0_002.png": decode.UNDECODABLE,
        "t0_003.png": decode.UNREADABLE, "t0_004.png": decode.SIZE_MISMATCH,
        "t0_006.png": decode.DUPLICATE_ID, "t0_999.png": decode.MISSING, "stray.png": decode.NO_ROW,
    }
    assert report["traversals"]["t0"]["accepted"] == 5 and report["traversals"]["t1"]["accepted"] == 10
    row = index.set_index("frame_id").loc["t0_005"]
    assert not row["gps_valid"]
    assert index["gps_valid"].sum() == len(index) - 1
    assert list(index.columns) == FRAME_INDEX_COLUMNS
    assert index["frame_id"].is_unique


def test_condition_from_luminance_is_reported(tmp_path):
    traversals, tables = _raw_layout(tmp_path, n=4)
    index, report = _run(traversals, tables, _params(tmp_path))
    assert set(index.loc[index["traversal"] == "t1", "condition"]) == {"night"}
    assert report["conditions"]["t1"]["source"] == "luminance"
    assert report["conditions"]["t0"]["source"] == "given"
    assert set(index.loc[index["traversal"] == "t1", "condition_source"]) == {"luminance"}


def test_too_many_bad_frames_fails_with_one_message(tmp_path):
    traversals, tables = _raw_layout(tmp_path, n=4)
    for rel in tables["t0"]["file"]:
        (tmp_path / rel).write_bytes(b"")
    with pytest.raises(TooManyBadFrames, match="4 of 8 frames"):
        _run(traversals, tables, _params(tmp_path, max_bad_fraction=0.3))


def test_missing_required_column_fails_naming_file_and_column(tmp_path):
    traversals, tables = _raw_layout(tmp_path, n=2)
    tables["t1"] = tables["t1"].drop(columns=["file"])
    with pytest.raises(ValueError, match=r"t1/metadata\.csv.*'file'"):
        _run(traversals, tables, _params(tmp_path))


def test_two_workers_give_the_same_index(tmp_path):
    traversals, tables = _raw_layout(tmp_path, n=6)
    one, _ = _run(traversals, tables, _params(tmp_path, workers=1))
    two, _ = _run(traversals, tables, _params(tmp_path, workers=2))
    pd.testing.assert_frame_equal(one, two)


def test_unknown_format_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="ingestion.format"):
        list_frames(pd.DataFrame(), {}, {}, _params(tmp_path, format="kitti"))


def test_real_frames_of_different_sizes_in_different_traversals(tmp_path):
    src = REALDATA / "aachen_sample"
    require_realdata(src)
    tables = {}
    for trav, names in (("day", ["ref0.jpg", "ref1.jpg", "ref2.jpg"]), ("night", ["query.jpg"])):
        rows = []
        for name in names:
            rel = f"{trav}/cam0/{name}"
            (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(src / name, tmp_path / rel)
            rows.append({"frame_id": f"{trav}_{Path(name).stem}", "camera": f"{trav}_cam", "file": rel})
        tables[trav] = pd.DataFrame(rows)
    traversals = pd.DataFrame({"traversal": ["day", "night"], "condition": ["", ""]})
    index, report = _run(traversals, tables, _params(tmp_path))
    assert report["rejected"] == 0
    sizes = index.groupby("traversal")[["width", "height"]].first()
    assert tuple(sizes.loc["day"]) == (1600, 1067) and tuple(sizes.loc["night"]) == (1600, 1200)
    assert index["channels"].eq(3).all()
    assert index["gps_valid"].eq(False).all() and index["timestamp"].isna().all()
    assert report["conditions"]["night"]["condition"] == "night"
    assert report["conditions"]["day"]["condition"] == "day"


def test_cambridge_scene_through_the_nodes(tmp_path):
    for i in range(3):
        (tmp_path / "seq1").mkdir(exist_ok=True)
        cv2.imwrite(str(tmp_path / f"seq1/frame{i:05d}.png"), _img(120, (18, 32)))
    header = "Visual Landmark Dataset V1\nImageFile, Camera Position [X Y Z W P Q R]\n\n"
    lines = "".join(f"seq1/frame{i:05d}.png {i} 0 0 1 0 0 0\n" for i in range(3))
    (tmp_path / "dataset_train.txt").write_text(header + lines)
    params = _params(tmp_path, format="cambridge", cambridge_root=str(tmp_path), raw_root=None)
    index, report = ingest(None, None, params, cameras={})
    assert index["frame_id"].tolist() == ["seq1_frame00000", "seq1_frame00001", "seq1_frame00002"]
    assert index["x"].tolist() == [0.0, 1.0, 2.0]
    assert report["splits"] == {"seq1": "train"} and report["format"] == "cambridge"
