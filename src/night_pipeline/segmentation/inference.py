"""Run a trained Mask R-CNN over frames; predictions as tensors (for metrics) or ``instances`` rows."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from contextlib import contextmanager

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from night_pipeline.annotation.masks import encode_rle
from night_pipeline.segmentation.data import image_tensor
from night_pipeline.segmentation.records import FrameRecord

MASK_THRESHOLD = 0.5  # the mask head gives per-pixel probabilities; Mask R-CNN's own cut
# Test-time settings of a trained Mask R-CNN (``segmentation.models.<name>.inference``; None: the
# model's own, as built): they decide no weight, so changing one needs no retraining.
TEST_TIME_DEFAULTS = {
    "rpn_pre_nms_top_n": None,  # proposals per FPN level scored before the RPN's NMS
    "rpn_post_nms_top_n": None,  # proposals kept after it: the box head's work per image
    "detections_per_img": None,  # detections kept after the box head's NMS: the mask head's work
}


@contextmanager
def test_time_settings(
    model: nn.Module,
    rpn_pre_nms_top_n: int | None = None,
    rpn_post_nms_top_n: int | None = None,
    detections_per_img: int | None = None,
    score_thresh: float | None = None,
) -> Iterator[nn.Module]:
    """``model`` with these test-time settings (counts >= 1, checked by the caller) for the
    duration of the block (None: left as it is), restored after; ``score_thresh`` is raised to,
    never lowered below, the model's own."""
    rpn, heads = model.rpn, model.roi_heads
    before = (rpn._pre_nms_top_n, rpn._post_nms_top_n, heads.detections_per_img, heads.score_thresh)
    try:
        if rpn_pre_nms_top_n is not None:
            rpn._pre_nms_top_n = {**rpn._pre_nms_top_n, "testing": rpn_pre_nms_top_n}
        if rpn_post_nms_top_n is not None:
            rpn._post_nms_top_n = {**rpn._post_nms_top_n, "testing": rpn_post_nms_top_n}
        if detections_per_img is not None:
            heads.detections_per_img = detections_per_img
        if score_thresh is not None:
            heads.score_thresh = max(heads.score_thresh, float(score_thresh))
        yield model
    finally:
        rpn._pre_nms_top_n, rpn._post_nms_top_n, heads.detections_per_img, heads.score_thresh = before


@torch.inference_mode()
def predict(
    model: nn.Module,
    records: Iterable[FrameRecord],
    batch_size: int = 2,
    device: str | torch.device | None = None,
    progress: bool = True,
) -> Iterator[tuple[FrameRecord, dict[str, torch.Tensor]]]:
    """Yield ``(record, prediction)``: ``boxes``, ``scores``, ``labels`` and binary ``masks`` (N, H, W)."""
    device = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    model.eval().to(device)
    records = list(records)
    for start in tqdm(
        range(0, len(records), batch_size), desc="mask r-cnn inference", disable=not progress, leave=False
    ):
        chunk = records[start : start + batch_size]
        outputs = model([image_tensor(r.path).to(device) for r in chunk])
        for record, out in zip(chunk, outputs, strict=True):
            yield (
                record,
                {
                    "boxes": out["boxes"].cpu(),
                    "scores": out["scores"].cpu(),
                    "labels": out["labels"].cpu(),
                    "masks": (out["masks"][:, 0] > MASK_THRESHOLD).cpu(),
                },
            )


def prediction_rows(
    record: FrameRecord,
    prediction: dict,
    class_names: list[str | None],
    model_name: str,
    score_threshold: float = 0.0,
) -> list[dict]:
    """Rows of the ``instances`` table for one frame (``source='predicted'``); label ``i`` is
    ``class_names[i - 1]``, and a label whose name is ``None`` (a COCO category the project does
    not use) is dropped."""
    rows = []
    masks = prediction["masks"].numpy().astype(np.uint8)
    height, width = masks.shape[1:] if masks.ndim == 3 and len(masks) else (None, None)
    for i, score in enumerate(prediction["scores"].tolist()):
        name = class_names[int(prediction["labels"][i]) - 1]
        if score < score_threshold or name is None:
            continue
        x0, y0, x1, y1 = (float(v) for v in prediction["boxes"][i].tolist())
        rle = encode_rle(masks[i])
        rows.append(
            {
                "frame_id": record.frame_id,
                "class": name,
                "score": float(score),
                "x0": x0,
                "y0": y0,
                "x1": x1,
                "y1": y1,
                "rle": rle["counts"],
                "height": int(height),
                "width": int(width),
                "source": "predicted",
                "model": model_name,
            }
        )
    return rows


def class_labels(
    record: FrameRecord, prediction: dict, label_names: list[str | None], classes: list[str]
) -> tuple[FrameRecord, dict]:
    """A prediction of a model with its own label set (``label_names[label - 1]``) renumbered as
    ``classes`` (label ``i`` is ``classes[i - 1]``); detections of other classes are dropped."""
    index = {c: i + 1 for i, c in enumerate(classes)}
    mapped = [index.get(label_names[int(label) - 1]) if label_names[int(label) - 1] else None
              for label in prediction["labels"].tolist()]
    keep = torch.tensor([m is not None for m in mapped], dtype=torch.bool)
    out = {k: v[keep] for k, v in prediction.items()}
    out["labels"] = torch.tensor([m for m in mapped if m is not None], dtype=torch.int64)
    return record, out
