"""Label images that fit no frame are logged (the count and a few names; they used to be only a
count inside ``annotation_report.json``), and a label file more than
``annotation.max_unmatched_fraction`` of whose images fit none (another drive's labels) stops the
import naming the file."""

import json
import logging

import pandas as pd
import pytest

from night_pipeline.annotation.canonical import UnmatchedLabelsError
from night_pipeline.checks import ParameterError
from night_pipeline.pipelines.annotation.nodes import import_annotations

FRAMES = pd.DataFrame({"frame_id": [f"t0_{i:03d}" for i in range(4)],
                       "path": [f"t0/cam0/t0_{i:03d}.png" for i in range(4)],
                       "width": 32, "height": 24})


def _import(tmp_path, names: list[str], **params) -> dict:
    """The import node on one user COCO file with an image (and a box on it) per name."""
    (tmp_path / "labels.json").write_text(json.dumps({
        "images": [{"id": i, "file_name": n, "width": 32, "height": 24} for i, n in enumerate(names)],
        "annotations": [{"id": i, "image_id": i, "category_id": 1, "bbox": [2, 2, 6, 6]}
                        for i in range(len(names))],
        "categories": [{"id": 1, "name": "traffic_sign"}],
    }))
    params = {"raw_root": str(tmp_path), "use_raw_annotations": False,
              "sources": [{"format": "coco", "path": "labels.json"}],
              "class_map": {"classes": ["traffic_sign"], "static": ["traffic_sign"]}, **params}
    return import_annotations({}, FRAMES, params)[1]


def test_one_image_in_four_fitting_no_frame_is_logged_with_its_name(tmp_path, caplog):
    names = ["t0_000.png", "t0_001.png", "t0_002.png", "other_drive/x_017.png"]
    with caplog.at_level(logging.WARNING, logger="night_pipeline.annotation.canonical"):
        report = _import(tmp_path, names)
    assert report["annotations"] == 3 and report["unmatched_images"] == 1
    (line,) = [r.getMessage() for r in caplog.records]
    assert line.startswith("annotation: 1 label image(s) fit no frame of frame_index "
                           "(1 annotation(s) dropped)")
    assert f"'other_drive/x_017.png' ({tmp_path / 'labels.json'})" in line


def test_a_file_most_of_whose_images_fit_no_frame_stops_the_import(tmp_path):
    names = ["t0_000.png", "x_001.png", "x_002.png", "x_003.png"]
    with pytest.raises(UnmatchedLabelsError) as err:
        _import(tmp_path, names)
    assert str(err.value).startswith(
        f"{tmp_path / 'labels.json'}: 3 of its 4 images fit no frame of frame_index, "
        "more than annotation.max_unmatched_fraction=0.5; e.g. ['x_001.png', 'x_002.png', 'x_003.png']")
    # half is not more than half; the threshold is the parameter's
    assert _import(tmp_path, names[:3] + ["t0_003.png"])["unmatched_images"] == 2
    assert _import(tmp_path, names, max_unmatched_fraction=0.75)["unmatched_images"] == 3
    with pytest.raises(UnmatchedLabelsError, match="more than annotation.max_unmatched_fraction=0.2"):
        _import(tmp_path, names[:3] + ["t0_003.png"], max_unmatched_fraction=0.2)


def test_the_threshold_is_a_fraction(tmp_path):
    with pytest.raises(ParameterError, match=r"max_unmatched_fraction must be a number in \[0, 1\]"):
        _import(tmp_path, ["t0_000.png"], max_unmatched_fraction=1.5)
