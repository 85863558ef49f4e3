"""Metadata naming a file outside raw_root (``..``, an absolute path, a symlink pointing out):
quarantined as ``outside_dataset`` and never opened."""

import os

import cv2
from tests.support import frame_image, ingest, ingestion_params, raw_layout

from night_pipeline.ingestion import decode


def test_paths_outside_raw_root_are_quarantined_unopened(tmp_path, monkeypatch):
    root = tmp_path / "raw"
    traversals, tables = raw_layout(root, n=6)
    outside = tmp_path / "outside.png"
    cv2.imwrite(str(outside), frame_image(200))
    os.symlink(outside, root / "t0/cam0/link.png")
    t0 = tables["t0"]
    t0.loc[0, "file"] = "../outside.png"
    t0.loc[1, "file"] = str(outside)
    t0.loc[2, "file"] = "t0/cam0/link.png"
    opened = []
    real = decode.read_bytes
    monkeypatch.setattr(decode, "read_bytes", lambda p: opened.append(str(p)) or real(p))
    index, report = ingest(traversals, tables, ingestion_params(root))
    outside_rows = [r for r in report["rejected_frames"] if r["reason"] == decode.OUTSIDE]
    assert sorted(r["frame_id"] for r in outside_rows) == ["t0_000", "t0_001", "t0_002"]
    assert all(
        "resolves outside" in r["detail"] and "allow_outside_root" in r["detail"] for r in outside_rows
    )
    assert str(outside) not in opened and not any(p.endswith("link.png") for p in opened)
    assert "t0_000" not in set(index["frame_id"]) and len(index) == 9


def test_allow_outside_root_lets_them_in(tmp_path):
    root = tmp_path / "raw"
    traversals, tables = raw_layout(root, n=4)
    cv2.imwrite(str(tmp_path / "outside.png"), frame_image(200))
    tables["t0"].loc[0, "file"] = "../outside.png"
    index, report = ingest(traversals, tables, ingestion_params(root, allow_outside_root=True))
    # the file the row named before is now a frame without a row
    assert report["reasons"] == {"frame_without_metadata_row": 1} and "t0_000" in set(index["frame_id"])
