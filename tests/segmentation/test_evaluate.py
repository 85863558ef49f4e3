"""Evaluation on hand-made predictions with known mAP (torchmetrics / pycocotools)."""

import numpy as np
import pytest
import torch

from night_pipeline.annotation.masks import encode_rle
from night_pipeline.segmentation.evaluate import evaluate_predictions
from night_pipeline.segmentation.records import FrameRecord


def _mask(y, x, size=10):
    m = np.zeros((64, 64), np.uint8)
    m[y : y + size, x : x + size] = 1
    return m


def _records():
    a, b, c = _mask(5, 5), _mask(30, 30), _mask(40, 5)
    return [
        FrameRecord("d", "unused.png", "day", [1, 2], [encode_rle(a), encode_rle(b)]),
        FrameRecord("n", "unused.png", "night", [1], [encode_rle(c)]),
    ], [a, b, c]


def _pred(masks, labels, scores):
    masks = np.stack(masks) if masks else np.zeros((0, 64, 64), np.uint8)
    boxes = []
    for m in masks:
        ys, xs = np.nonzero(m)
        boxes.append([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1])
    return {
        "boxes": torch.tensor(np.array(boxes), dtype=torch.float32).reshape(-1, 4),
        "scores": torch.tensor(scores, dtype=torch.float32),
        "labels": torch.tensor(labels),
        "masks": torch.from_numpy(masks).bool(),
    }


def test_perfect_predictions_score_one():
    records, (a, b, c) = _records()
    out = evaluate_predictions(
        records, [_pred([a, b], [1, 2], [0.9, 0.8]), _pred([c], [1], [0.9])], ["sign", "lamp"]
    )
    for iou in ("bbox", "segm"):
        assert out["overall"][iou]["map"] == 1.0 and out["overall"][iou]["map_50"] == 1.0
        assert out["per_condition"]["night"][iou]["per_class"]["sign"]["map_50"] == 1.0
        assert out["per_condition"]["night"][iou]["per_class"]["lamp"]["map_50"] is None  # no lamp at night


def test_one_of_two_found_gives_coco_half_recall_ap():
    records, (a, b, c) = _records()
    shifted = np.roll(a, 40, axis=1)  # a false positive far from any sign
    preds = [_pred([a, shifted], [1, 1], [0.9, 0.95]), _pred([], [], [])]
    out = evaluate_predictions(records, preds, ["sign", "lamp"])
    sign = out["overall"]["bbox"]["per_class"]["sign"]["map_50"]
    # recall 1/2 reached at precision 1/2 (the false positive scores higher): 51 of 101 recall points
    assert sign == pytest.approx(0.5 * 51 / 101, abs=1e-3)
    assert out["overall"]["bbox"]["per_class"]["lamp"]["map_50"] == 0.0
    assert out["per_condition"]["night"]["bbox"]["map_50"] == 0.0
    assert out["per_condition"]["day"]["frames"] == 1 and out["overall"]["instances"] == 3


def test_misaligned_inputs_are_refused():
    records, _ = _records()
    with pytest.raises(ValueError, match="2 frames but 1 predictions"):
        evaluate_predictions(records, [_pred([], [], [])], ["sign"])


def test_a_prediction_at_iou_0_6_counts_at_50_and_not_at_75():
    """Per-class AP50 and AP75 read at their own IoU thresholds (a mix-up of the threshold
    index gives the same answer on exact or disjoint predictions, not here)."""
    records, (a, b, c) = _records()
    off = np.roll(a, 2, axis=1)  # 10x10 shifted by 2 px: IoU 80 / 120 = 0.67
    preds = [_pred([off, b], [1, 2], [0.9, 0.9]), _pred([np.roll(c, 2, axis=1)], [1], [0.9])]
    out = evaluate_predictions(records, preds, ["sign", "lamp"])
    for iou in ("bbox", "segm"):
        sign = out["overall"][iou]["per_class"]["sign"]
        assert sign["map_50"] == 1.0 and sign["map_75"] == 0.0
        lamp = out["overall"][iou]["per_class"]["lamp"]
        assert lamp["map_50"] == 1.0 and lamp["map_75"] == 1.0
