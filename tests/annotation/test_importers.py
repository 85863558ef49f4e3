"""Importers (COCO polygon/RLE, LabelMe, CVAT) and the canonical set: every bad input is named or counted."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from night_pipeline.annotation.canonical import build_canonical
from night_pipeline.annotation.classmap import ClassMap, UnknownClassError
from night_pipeline.annotation.importers import AnnotationFormatError, read_labels
from night_pipeline.annotation.masks import decode_rle, encode_rle


@pytest.fixture
def frame_index() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "frame_id": ["t_00000", "t_00001"],
            "path": ["t/cam0/t_00000.png", "t/cam0/t_00001.png"],
            "width": [40, 40],
            "height": [30, 30],
            "condition": ["day", "day"],
        }
    )


@pytest.fixture
def class_map() -> ClassMap:
    return ClassMap(
        classes=["traffic_sign", "car"],
        aliases={"sign": "traffic_sign"},
        static=["traffic_sign"],
        dynamic=["car"],
        ignore=["tree"],
    )


def _coco(annotations, images=None):
    return {
        "images": images or [{"id": 1, "file_name": "t/cam0/t_00000.png", "width": 40, "height": 30}],
        "annotations": annotations,
        "categories": [
            {"id": 1, "name": "sign"},
            {"id": 2, "name": "car"},
            {"id": 3, "name": "tree"},
            {"id": 4, "name": "boat"},
        ],
    }


def _write(tmp_path, name, data):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return path


def test_coco_polygon_rle_and_uncompressed_rle(tmp_path, frame_index, class_map):
    mask = np.zeros((30, 40), np.uint8)
    mask[5:10, 20:30] = 1
    uncompressed = {"size": [30, 40], "counts": [605] + [5, 25] * 9 + [5, 320]}  # column-major runs
    path = _write(
        tmp_path,
        "c.json",
        _coco(
            [
                {
                    "id": 1,
                    "image_id": 1,
                    "category_id": 1,
                    "segmentation": [[0, 0, 10, 0, 10, 10, 0, 10]],
                    "object_id": "s1",
                },
                {"id": 2, "image_id": 1, "category_id": 2, "segmentation": encode_rle(mask)},
                {"id": 3, "image_id": 1, "category_id": 2, "segmentation": uncompressed},
            ]
        ),
    )
    coco, report = build_canonical([read_labels("coco", path)], frame_index, class_map)
    assert report["annotations"] == 3 and report["per_class"] == {"car": 2, "traffic_sign": 1}
    assert coco["images"][0]["frame_id"] == "t_00000"
    first = coco["annotations"][0]
    assert first["object_id"] == "s1" and first["category_id"] == 1
    assert 95 <= first["area"] <= 121 and first["bbox"][:2] == [0, 0]
    assert np.array_equal(decode_rle(coco["annotations"][1]["segmentation"]), mask)
    assert np.array_equal(decode_rle(coco["annotations"][2]["segmentation"]), mask)
    assert {c["name"]: c["supercategory"] for c in coco["categories"]} == {
        "traffic_sign": "static",
        "car": "dynamic",
    }


def test_invalid_json_names_file_and_position(tmp_path):
    path = _write(tmp_path, "broken.json", '{"images": [\n  {"id": 1,,}\n]}')
    with pytest.raises(AnnotationFormatError, match=r"broken.json: invalid JSON at line 2 column"):
        read_labels("coco", path)


@pytest.mark.parametrize(
    ("annotation", "message"),
    [
        (
            {"id": 7, "image_id": 9, "category_id": 1, "bbox": [0, 0, 2, 2]},
            r"annotations\[0\] \(id 7\) refers to image_id 9",
        ),
        ({"id": 7, "image_id": 1, "category_id": 99, "bbox": [0, 0, 2, 2]}, r"category_id 99"),
        ({"id": 7, "image_id": 1, "category_id": 1, "segmentation": [[0, 0, 1, 1]]}, r"polygons must be"),
        ({"id": 7, "image_id": 1, "category_id": 1}, r"no segmentation and no bbox"),
        ({"id": 7, "category_id": 1, "bbox": [0, 0, 2, 2]}, r"annotations\[0\] has no 'image_id'"),
    ],
)
def test_coco_bad_entries(tmp_path, annotation, message):
    with pytest.raises(AnnotationFormatError, match=message):
        read_labels("coco", _write(tmp_path, "c.json", _coco([annotation])))


def test_coco_duplicate_image_ids_stop(tmp_path):
    images = [{"id": 1, "file_name": "a.png"}, {"id": 1, "file_name": "b.png"}]
    with pytest.raises(AnnotationFormatError, match=r"images\[1\] repeats image id 1"):
        read_labels("coco", _write(tmp_path, "c.json", _coco([], images)))


def test_unknown_class_stops_alias_maps_ignore_counts(tmp_path, frame_index, class_map):
    boat = _write(
        tmp_path, "boat.json", _coco([{"id": 1, "image_id": 1, "category_id": 4, "bbox": [0, 0, 4, 4]}])
    )
    with pytest.raises(UnknownClassError, match=r"unknown class 'boat' in .*boat.json"):
        build_canonical([read_labels("coco", boat)], frame_index, class_map)
    tree = _write(
        tmp_path,
        "tree.json",
        _coco(
            [
                {"id": 1, "image_id": 1, "category_id": 3, "bbox": [0, 0, 4, 4]},
                {"id": 2, "image_id": 1, "category_id": 1, "bbox": [0, 0, 4, 4]},
            ]
        ),
    )
    coco, report = build_canonical([read_labels("coco", tree)], frame_index, class_map)
    assert report["ignored_per_class"] == {"tree": 1}
    assert report["per_class"] == {"traffic_sign": 1}


def test_clipping_unmatched_duplicates_reported(tmp_path, frame_index, class_map):
    images = [
        {"id": 1, "file_name": "t_00000.png", "width": 40, "height": 30},
        {"id": 2, "file_name": "other/x_00009.png", "width": 40, "height": 30},
    ]
    path = _write(
        tmp_path,
        "c.json",
        _coco(
            [
                {
                    "id": 1,
                    "image_id": 1,
                    "category_id": 2,
                    "segmentation": [[30, 20, 60, 20, 60, 50, 30, 50]],
                    "object_id": "car_1",
                },
                {"id": 1, "image_id": 1, "category_id": 2, "bbox": [1, 1, 3, 3], "object_id": "car_1"},
                {"id": 3, "image_id": 2, "category_id": 2, "bbox": [1, 1, 3, 3]},
            ],
            images,
        ),
    )
    coco, report = build_canonical([read_labels("coco", path)], frame_index, class_map)
    assert report["polygons_clipped"] == 1
    assert coco["annotations"][0]["bbox"] == [30, 20, 10, 10]  # clipped at the image border
    assert report["unmatched_images"] == 1 and report["unmatched_annotations"] == 1
    assert report["unmatched"][0]["image"] == "other/x_00009.png"
    kinds = sorted(d["kind"] for d in report["duplicate_details"])
    assert kinds == ["annotation id", "object_id in one frame"]
    assert report["frames_without_labels"] == 1


def test_size_mismatch_names_file_and_frame(tmp_path, frame_index, class_map):
    images = [{"id": 1, "file_name": "t_00000.png", "width": 80, "height": 30}]
    path = _write(tmp_path, "c.json", _coco([], images))
    with pytest.raises(ValueError, match=r"c.json: image 't_00000.png' has width 80, .* frame_index has 40"):
        build_canonical([read_labels("coco", path)], frame_index, class_map)


def test_labelme_shapes(tmp_path, frame_index, class_map):
    data = {
        "imagePath": "../images/t_00001.png",
        "imageWidth": 40,
        "imageHeight": 30,
        "shapes": [
            {
                "label": "Sign",
                "points": [[1, 1], [9, 1], [9, 9], [1, 9]],
                "shape_type": "polygon",
                "group_id": 3,
            },
            {"label": "car", "points": [[10, 10], [20, 16]], "shape_type": "rectangle"},
            {"label": "car", "points": [[30, 15], [34, 15]], "shape_type": "circle"},
            {"label": "car", "points": [[0, 0], [5, 5]], "shape_type": "line"},
        ],
    }
    coco, report = build_canonical(
        [read_labels("labelme", _write(tmp_path, "l.json", data))], frame_index, class_map
    )
    assert coco["images"][0]["frame_id"] == "t_00001"
    assert [a["category_id"] for a in coco["annotations"]] == [1, 2, 2]
    assert coco["annotations"][0]["object_id"] == "Sign_3"
    assert coco["annotations"][1]["bbox"] == [10, 10, 10, 6]
    assert 40 <= coco["annotations"][2]["area"] <= 60  # circle of radius 4
    assert report["skipped_shapes"] == {"labelme shape_type 'line' (no area)": 1}


def test_labelme_bad_inputs(tmp_path):
    with pytest.raises(AnnotationFormatError, match=r"l.json: the file has no 'imagePath'"):
        read_labels("labelme", _write(tmp_path, "l.json", {"shapes": []}))
    bad = {
        "imagePath": "a.png",
        "shapes": [{"label": "car", "points": [[0, 0], [1, 1]], "shape_type": "polygon"}],
    }
    with pytest.raises(AnnotationFormatError, match=r"shapes\[0\] \('car'\) polygon has 2 points"):
        read_labels("labelme", _write(tmp_path, "l2.json", bad))
    with pytest.raises(AnnotationFormatError, match=r"l3.json: invalid JSON at line 1 column"):
        read_labels("labelme", _write(tmp_path, "l3.json", "{nope"))


CVAT = """<?xml version="1.0" encoding="utf-8"?>
<annotations>
  <version>1.1</version>
  <image id="0" name="t_00000.png" width="40" height="30">
    <box label="car" occluded="0" xtl="2" ytl="3" xbr="12" ybr="9">
      <attribute name="object_id">car_9</attribute>
    </box>
    <polygon label="traffic-sign" points="20,2;28,2;28,10;20,10"/>
    <mask label="car" rle="2, 3, 1, 3" left="30" top="20" width="3" height="3"/>
    <polyline label="car" points="0,0;3,3"/>
  </image>
</annotations>
"""


def test_cvat_elements(tmp_path, frame_index):
    cmap = ClassMap(classes=["traffic_sign", "car"], aliases={"traffic-sign": "traffic_sign"})
    coco, report = build_canonical([read_labels("cvat", _write(tmp_path, "a.xml", CVAT))], frame_index, cmap)
    anns = coco["annotations"]
    assert [a["category_id"] for a in anns] == [2, 1, 2]
    assert anns[0]["object_id"] == "car_9" and anns[0]["bbox"] == [2, 3, 10, 6]
    mask = decode_rle(anns[2]["segmentation"])
    expected = np.zeros((30, 40), np.uint8)
    expected[20:23, 30:33] = np.array([0, 0, 1, 1, 1, 0, 1, 1, 1]).reshape(3, 3)
    assert np.array_equal(mask, expected)
    assert report["skipped_shapes"] == {"cvat <polyline> (no area)": 1}


def test_cvat_bad_inputs(tmp_path):
    with pytest.raises(AnnotationFormatError, match=r"bad.xml: invalid XML at line 3 column"):
        read_labels("cvat", _write(tmp_path, "bad.xml", "<annotations>\n<image name='a'>\n</imag>\n"))
    wrong = (
        "<annotations><image name='a.png' width='4' height='4'><mask label='car' rle='1, 2' left='0' "
        "top='0' width='2' height='2'/></image></annotations>"
    )
    with pytest.raises(AnnotationFormatError, match=r"<mask>.*covers 3 pixels"):
        read_labels("cvat", _write(tmp_path, "m.xml", wrong))
    with pytest.raises(AnnotationFormatError, match=r"root element must be <annotations>"):
        read_labels("cvat", _write(tmp_path, "r.xml", "<root/>"))


def test_unknown_format_and_missing_file(tmp_path):
    with pytest.raises(ValueError, match="unknown format 'yolo'"):
        read_labels("yolo", tmp_path / "x")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_labels("coco", tmp_path / "missing.json")
