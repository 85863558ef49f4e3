"""A COCO box of negative size is malformed, not silently flipped into another box."""

import pytest

from night_pipeline.annotation.importers import AnnotationFormatError, read_coco

COCO = {"images": [{"id": 1, "file_name": "t0/cam0/t0_000.png"}], "categories": [{"id": 1, "name": "sign"}]}


@pytest.mark.parametrize("bbox", [[80, 60, -30, -20], [80, 60, 0, 5], [1, 2, 3], [1, 2, "x", 4]])
def test_malformed_boxes_are_refused_with_the_annotation(tmp_path, bbox):
    data = {**COCO, "annotations": [{"id": 7, "image_id": 1, "category_id": 1, "bbox": bbox}]}
    with pytest.raises(AnnotationFormatError, match=r"f\.json: annotations\[0\] \(id 7\) bbox must be"):
        read_coco(tmp_path / "f.json", data)


def test_a_good_box_is_kept_as_written(tmp_path):
    data = {**COCO, "annotations": [{"id": 7, "image_id": 1, "category_id": 1, "bbox": [50, 40, 30, 20]}]}
    (label,) = read_coco(tmp_path / "f.json", data).labels
    assert label.kind == "box" and label.geometry == [50.0, 40.0, 30.0, 20.0]
