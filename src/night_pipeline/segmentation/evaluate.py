"""Mask R-CNN evaluation with torchmetrics' ``MeanAveragePrecision`` (bbox, segm) per class and condition."""

from __future__ import annotations

import math
from collections.abc import Iterable

import torch
from torchmetrics.detection import MeanAveragePrecision

from night_pipeline.segmentation.data import target_tensors
from night_pipeline.segmentation.records import FrameRecord

IOU_TYPES = ("bbox", "segm")


def _finite(value) -> float | None:
    value = float(value)
    return None if math.isnan(value) or value < 0 else round(value, 4)


def _metric() -> MeanAveragePrecision:
    return MeanAveragePrecision(
        iou_type=list(IOU_TYPES), class_metrics=True, extended_summary=True, backend="pycocotools"
    )


def _ap_at(precision: torch.Tensor, iou_index: int, k: int) -> float:
    """COCO AP of class column ``k`` at one IoU threshold (area all, max detections 100); -1 if no truth."""
    p = precision[iou_index, :, k, 0, -1]
    return -1.0 if bool((p < 0).all()) else float(p.clamp(min=0).mean())


def _target(record: FrameRecord, height: int, width: int) -> dict[str, torch.Tensor]:
    t = target_tensors(record, height, width)
    return {"boxes": t["boxes"], "labels": t["labels"], "masks": t["masks"].bool()}


class _Accumulator:
    """One ``MeanAveragePrecision`` fed frame by frame (it keeps masks as RLE, so memory stays small)."""

    def __init__(self) -> None:
        self.metric = _metric()
        self.frames = self.instances = self.predictions = 0

    def add(self, pred: dict, target: dict) -> None:
        self.metric.update([pred], [target])
        self.frames += 1
        self.instances += len(target["labels"])
        self.predictions += len(pred["labels"])

    def summary(self, class_names: list[str]) -> dict:
        """mAP / AP50 / AP75 for bbox and segm, overall and per class (``None`` where a class is absent)."""
        if not self.frames:
            return {"frames": 0}
        res = self.metric.compute()
        out: dict = {"frames": self.frames, "instances": self.instances, "predictions": self.predictions}
        classes = res["classes"].tolist() if res["classes"].ndim else [int(res["classes"])]
        for iou in IOU_TYPES:
            out[iou] = {key: _finite(res[f"{iou}_{key}"]) for key in ("map", "map_50", "map_75")}
            per_class = {name: dict.fromkeys(("map", "map_50", "map_75")) for name in class_names}
            values = res[f"{iou}_map_per_class"]
            values = values.tolist() if values.ndim else [float(values)]
            precision = res[f"{iou}_precision"]
            for k, (label, value) in enumerate(zip(classes, values, strict=True)):
                per_class[class_names[int(label) - 1]] = {
                    "map": _finite(value),
                    "map_50": _finite(_ap_at(precision, 0, k)),
                    "map_75": _finite(_ap_at(precision, 5, k)),
                }
            out[iou]["per_class"] = per_class
        return out


def evaluate_predictions(records: list[FrameRecord], predictions: list[dict], class_names: list[str]) -> dict:
    """Metrics overall and per condition for predictions aligned with ``records``.

    ``predictions[i]`` has ``boxes`` (xyxy), ``scores``, ``labels`` (1-based) and binary ``masks`` (N, H, W).
    Classes with no ground truth in a subset get ``None`` AP (COCO's -1).
    """
    if len(records) != len(predictions):
        raise ValueError(f"evaluation: {len(records)} frames but {len(predictions)} predictions")
    return evaluate_stream(zip(records, predictions, strict=True), class_names)


def evaluate_stream(pairs: Iterable[tuple[FrameRecord, dict]], class_names: list[str]) -> dict:
    """:func:`evaluate_predictions` over ``(record, prediction)`` pairs as inference yields them: each
    frame's masks go into the metrics (as RLE) and are dropped, so memory does not grow with the frames."""
    overall = _Accumulator()
    by_condition: dict[str, _Accumulator] = {}
    for record, pred in pairs:
        masks = pred["masks"]
        if masks.ndim == 4:
            masks = masks[:, 0]
        height, width = (int(masks.shape[-2]), int(masks.shape[-1])) if len(masks) else _shape(record)
        p = {
            "boxes": pred["boxes"].float(),
            "scores": pred["scores"].float(),
            "labels": pred["labels"].long(),
            "masks": masks.bool(),
        }
        target = _target(record, height, width)
        overall.add(p, target)
        by_condition.setdefault(record.condition or "unknown", _Accumulator()).add(p, target)
    return {
        "overall": overall.summary(class_names),
        "per_condition": {c: a.summary(class_names) for c, a in sorted(by_condition.items())},
    }


def _shape(record: FrameRecord) -> tuple[int, int]:
    if record.rles:
        h, w = record.rles[0]["size"]
        return int(h), int(w)
    from night_pipeline.frames import read_frame

    image = read_frame(record.path, "rgb01")
    return image.shape[0], image.shape[1]
