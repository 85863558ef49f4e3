"""A label whose image name fits frames of two traversals (``cam0/000003.png`` or ``000003.png``
when ``day_1`` and ``day_2`` both have that file) stops the import naming the label file, the name
and every candidate frame (it used to attach to the first traversal without a word). A name that
says which frame it is still finds it."""

import json

import pandas as pd
import pytest

from night_pipeline.annotation.canonical import AmbiguousLabelError
from night_pipeline.pipelines.annotation.nodes import import_annotations

TRAVERSALS = ("day_1", "day_2")


def _frame_index() -> pd.DataFrame:
    rows = [{"frame_id": f"{t}_{i:06d}", "traversal": t, "path": f"{t}/cam0/{i:06d}.png", "width": 32,
             "height": 24} for t in TRAVERSALS for i in range(5)]
    return pd.DataFrame(rows)


def _import(tmp_path, file_name: str) -> dict:
    """The import node on one user COCO file whose one image is ``file_name`` (a box on it)."""
    (tmp_path / "labels.json").write_text(json.dumps({
        "images": [{"id": 1, "file_name": file_name, "width": 32, "height": 24}],
        "annotations": [{"id": 1, "image_id": 1, "category_id": 1, "bbox": [2, 2, 6, 6]}],
        "categories": [{"id": 1, "name": "traffic_sign"}],
    }))
    params = {"raw_root": str(tmp_path), "use_raw_annotations": False,
              "sources": [{"format": "coco", "path": "labels.json"}],
              "class_map": {"classes": ["traffic_sign"], "static": ["traffic_sign"]}}
    coco, _ = import_annotations({}, _frame_index(), params)
    return coco


@pytest.mark.parametrize("file_name", ["cam0/000003.png", "000003.png", "000003.jpg", "images/000003.png"])
def test_a_name_fitting_both_traversals_is_refused_naming_every_candidate(tmp_path, file_name):
    with pytest.raises(AmbiguousLabelError) as err:
        _import(tmp_path, file_name)
    message = str(err.value)
    assert message.startswith(f"{tmp_path / 'labels.json'}: image {file_name!r} fits 2 frames")
    assert "day_1_000003 (day_1/cam0/000003.png), day_2_000003 (day_2/cam0/000003.png)" in message


@pytest.mark.parametrize("file_name", ["day_2/cam0/000003.png", "/home/me/drive/day_2/cam0/000003.png",
                                       "day_2_000003.png"])
def test_a_name_that_says_which_frame_finds_it(tmp_path, file_name):
    (image,) = _import(tmp_path, file_name)["images"]
    assert image["frame_id"] == "day_2_000003"
