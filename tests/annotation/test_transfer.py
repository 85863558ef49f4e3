"""Label transfer through the pair homography, and its agreement with night ground truth."""

import numpy as np
import pandas as pd

from night_pipeline.annotation.masks import decode_rle, encode_rle
from night_pipeline.annotation.transfer import transfer_labels


def _coco():
    day = np.zeros((20, 30), np.uint8)
    day[5:10, 5:10] = 1
    night = np.zeros((20, 30), np.uint8)
    night[5:10, 8:13] = 1  # the same sign, 3 px to the right at night
    car = np.zeros((20, 30), np.uint8)
    car[12:18, 0:6] = 1
    return {
        "images": [
            {"id": 1, "frame_id": "d0", "file_name": "d0.png", "width": 30, "height": 20},
            {"id": 2, "frame_id": "n0", "file_name": "n0.png", "width": 30, "height": 20},
        ],
        "annotations": [
            {
                "id": 1,
                "image_id": 1,
                "category_id": 1,
                "segmentation": encode_rle(day),
                "object_id": "sign_1",
            },
            {"id": 2, "image_id": 1, "category_id": 2, "segmentation": encode_rle(car), "object_id": "car_1"},
            {
                "id": 3,
                "image_id": 2,
                "category_id": 1,
                "segmentation": encode_rle(night),
                "object_id": "sign_1",
            },
        ],
        "categories": [
            {"id": 1, "name": "traffic_sign", "supercategory": "static"},
            {"id": 2, "name": "car", "supercategory": "dynamic"},
        ],
    }


def _pairs(h):
    return pd.DataFrame(
        {
            "night_frame_id": ["n0", "n1"],
            "day_frame_id": ["d0", None],
            "gps_distance_m": [1.0, None],
            "inliers": [50, 0],
            "homography": [list(np.ravel(h)), None],
            "status": ["verified", "unpaired"],
        }
    )


def test_shift_homography_transfers_exactly():
    shift = np.array([[1, 0, 3], [0, 1, 0], [0, 0, 1]], float)
    out, report = transfer_labels(_coco(), _pairs(shift), ["traffic_sign"], ["verified"])
    assert report["pairs_used"] == 1 and report["pairs_skipped_status"] == 1
    assert report["transferred"] == 1  # the car is dynamic: not transferred
    assert report["agreement"]["mean_mask_iou"] == 1.0 and report["matched_by_object_id"] == 1
    mask = decode_rle(out["annotations"][0]["segmentation"])
    assert mask[5:10, 8:13].all() and mask.sum() == 25
    assert out["images"][0]["frame_id"] == "n0" and out["annotations"][0]["object_id"] == "sign_1"


def test_identity_homography_reports_partial_agreement():
    _, report = transfer_labels(_coco(), _pairs(np.eye(3)), ["traffic_sign"], ["verified"])
    assert abs(report["agreement"]["mean_mask_iou"] - 10 / 40) < 1e-3  # 2x5 overlap of two 5x5 squares
    assert report["agreement"]["share_iou_ge_0.5"] == 0.0


def test_outside_the_image_is_dropped_and_counted():
    away = np.array([[1, 0, 100], [0, 1, 0], [0, 0, 1]], float)
    out, report = transfer_labels(_coco(), _pairs(away), ["traffic_sign"], ["verified"])
    assert report["dropped_outside"] == 1 and out["annotations"] == []
