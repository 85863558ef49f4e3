"""``cameras.json`` is checked by ingestion: a mapping, every camera a frame names, positive
intrinsics, the frames' own size. Unreadable JSON is named by the catalog's dataset."""

import pytest
from kedro.io import DataCatalog, DatasetError
from tests.support import ingest, ingestion_params, pinhole_cameras, raw_layout

GOOD = pinhole_cameras({"cam0": (32, 24)})


@pytest.mark.parametrize(
    ("cameras", "message"),
    [
        ([1, 2], r"cameras\.json: expected \{camera: .* got a list"),
        ({}, r"cameras\.json: no camera 'cam0', which 8 frame\(s\) name \(e\.g\. t0/cam0/t0_000\.png\)"),
        (
            {"cam0": {**GOOD["cam0"], "fx": 0}},
            r"cameras\.json: camera 'cam0' fx must be a positive number, got 0",
        ),
        (
            pinhole_cameras({"cam0": (640, 480)}),
            r"cameras\.json: camera 'cam0' is 640x480, its frames are 32x24",
        ),
    ],
)
def test_bad_cameras_are_named(tmp_path, cameras, message):
    traversals, tables = raw_layout(tmp_path, n=4)
    with pytest.raises(ValueError, match=message):
        ingest(traversals, tables, ingestion_params(tmp_path), cameras)


def test_good_cameras_pass(tmp_path):
    traversals, tables = raw_layout(tmp_path, n=4)
    index, _ = ingest(traversals, tables, ingestion_params(tmp_path), GOOD)
    assert len(index) == 8


@pytest.mark.parametrize("content", [None, "{not json"])
def test_missing_or_invalid_cameras_json_names_the_file(tmp_path, content):
    path = tmp_path / "cameras.json"
    if content is not None:
        path.write_text(content)
    catalog = DataCatalog.from_config({"raw_cameras": {"type": "json.JSONDataset", "filepath": str(path)}})
    with pytest.raises(DatasetError, match=r"cameras\.json"):
        catalog.load("raw_cameras")
