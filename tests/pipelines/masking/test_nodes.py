"""Node-level tests of the masking pipeline."""

from __future__ import annotations

import cv2
import numpy as np
import pandas as pd
import pytest

from night_pipeline.annotation.masks import encode_rle
from night_pipeline.pipelines.masking.nodes import (
    build_dynamic_masks,
    compute_channel_statistics,
    compute_masking_metrics,
)

H, W = 20, 40
PARAMS = {"dynamic_classes": ["person", "car", "dog"], "min_score": 0.5, "dilation_px": 0,
          "statistics_stride": 1}


def _box_mask(y0, y1, x0, x1):
    m = np.zeros((H, W), bool)
    m[y0:y1, x0:x1] = True
    return m


def _frame_index(tmp_path=None):
    rows = []
    for i, cond in enumerate(["day", "night", "night"]):
        rows.append({"frame_id": f"f{i}", "traversal": f"t_{cond}", "condition": cond, "width": W,
                     "height": H, "path": f"f{i}.png"})
        if tmp_path is not None:
            cv2.imwrite(str(tmp_path / f"f{i}.png"), np.full((H, W), 10 * (i + 1), np.uint8))
    return pd.DataFrame(rows)


def _instances(source="predicted"):
    rows = [("f0", "car", 0.9, _box_mask(0, 10, 0, 20)),      # 200 px = 25 %
            ("f0", "traffic_sign", 0.9, _box_mask(0, 5, 30, 35)),
            ("f1", "person", 0.3, _box_mask(0, 20, 0, 40)),   # below min_score: ignored
            ("f1", "dog", 0.8, _box_mask(10, 12, 10, 12))]    # 4 px = 0.5 %
    return pd.DataFrame([{"frame_id": f, "class": c, "score": s, "rle": encode_rle(m)["counts"],
                          "height": H, "width": W, "source": source, "model": "m"} for f, c, s, m in rows])


def _annotations():
    car = encode_rle(_box_mask(0, 10, 0, 10))  # truth: half of the predicted car
    return {"images": [{"id": 1, "frame_id": "f0", "width": W, "height": H}],
            "categories": [{"id": 1, "name": "car"}, {"id": 2, "name": "person"},
                           {"id": 3, "name": "traffic_sign"}],
            "annotations": [{"id": 1, "image_id": 1, "category_id": 1, "segmentation": car}]}


def test_masks_cover_the_dynamic_classes_above_the_score_threshold():
    masks, stats = build_dynamic_masks(_frame_index(), _instances(), PARAMS)
    assert set(masks) == {"f0", "f1", "f2"}
    m0 = masks["f0"]()
    assert m0.dtype == np.uint8 and set(np.unique(m0)) == {0, 255}
    assert (m0[0:10, 0:20] == 255).all() and (m0[0:5, 30:35] == 0).all()
    stats = stats.set_index("frame_id")
    assert stats.loc["f0", "masked_fraction"] == pytest.approx(0.25)
    assert stats.loc["f1", "masked_fraction"] == pytest.approx(4 / 800)
    assert stats.loc["f1", "count_person"] == 0 and stats.loc["f1", "count_dog"] == 1
    assert stats.loc["f2", "objects"] == 0 and not masks["f2"]().any()


def test_metrics_bin_fractions_and_compare_with_ground_truth():
    fi = _frame_index()
    _, stats = build_dynamic_masks(fi, _instances(), PARAMS)
    metrics = compute_masking_metrics(stats, _instances(), _annotations(), fi, PARAMS)
    assert metrics["masked_fraction_histogram"] == {"0-5%": 2, "5-15%": 0, "15-35%": 1, ">35%": 0}
    assert metrics["classes_not_produced"] == []  # car, person (annotations), dog (instances)
    iou = metrics["iou_vs_ground_truth"]
    # f0: truth 100 px inside the predicted 200 px; f1: a predicted dog where truth has none
    assert iou["pixel_iou"] == pytest.approx(100 / 204)
    assert iou["by_condition"]["day"] == pytest.approx(0.5)
    params = {**PARAMS, "dynamic_classes": ["car", "giraffe"]}
    assert compute_masking_metrics(stats, _instances(), _annotations(), fi, params)[
        "classes_not_produced"] == ["giraffe"]


def test_ground_truth_masks_are_not_scored_against_themselves():
    fi = _frame_index()
    inst = _instances("ground_truth")
    _, stats = build_dynamic_masks(fi, inst, PARAMS)
    metrics = compute_masking_metrics(stats, inst, _annotations(), fi, PARAMS)
    assert "by construction" in metrics["iou_vs_ground_truth"]["note"]


def test_channel_statistics_over_the_frames(tmp_path):
    stats = compute_channel_statistics(_frame_index(tmp_path), {**PARAMS, "raw_root": str(tmp_path)})
    assert stats["mean"] == [pytest.approx(20.0)]
    assert stats["std"] == [pytest.approx(np.std([10, 20, 30]))]
    with pytest.raises(FileNotFoundError, match="missing.png"):
        fi = _frame_index(tmp_path)
        fi.loc[0, "path"] = "missing.png"
        compute_channel_statistics(fi, {**PARAMS, "raw_root": str(tmp_path)})
