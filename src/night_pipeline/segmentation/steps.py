"""The segmentation stage's steps (no Kedro): the Mask R-CNN of a model's parameters trained on the
labelled train frames (or a user's COCO checkpoint used as it is), its evaluation on the test
split, its instances over every frame, and the ``instances`` table later stages read. Every step
takes the shared ``segmentation`` block and its model's block, so it runs once per model. The
modules that need torch are imported inside the functions that use them.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import pandas as pd

from night_pipeline import checks
from night_pipeline.annotation.masks import encode_rle
from night_pipeline.segmentation.records import INSTANCE_COLUMNS, FrameRecord

if TYPE_CHECKING:
    from torch import nn

    from night_pipeline.segmentation.data import FrameDataset
    from night_pipeline.segmentation.train import TrainConfig

SOURCES = ("predicted", "ground_truth")


def _device(shared: dict) -> str:
    import torch

    device = shared.get("device", "auto")
    return ("cuda" if torch.cuda.is_available() else "cpu") if device in (None, "auto") else device


def _records(
    frame_index: pd.DataFrame,
    annotations: dict,
    classes: list[str],
    raw_root: str,
    frame_ids: set[str] | None = None,
) -> list[FrameRecord]:
    """Labelled frames (those in ``annotations``) as records with the model's label indices."""
    names = {c["id"]: c["name"] for c in annotations["categories"]}
    by_image: dict[int, list[dict]] = {}
    for a in annotations["annotations"]:
        by_image.setdefault(a["image_id"], []).append(a)
    conditions = dict(
        zip(frame_index["frame_id"].astype(str), frame_index["condition"].fillna("").astype(str), strict=True)
    )
    records = []
    for im in annotations["images"]:
        fid = im["frame_id"]
        if fid not in conditions or (frame_ids is not None and fid not in frame_ids):
            continue
        anns = [a for a in by_image.get(im["id"], []) if names[a["category_id"]] in classes]
        records.append(
            FrameRecord(
                fid,
                str(Path(raw_root) / im["file_name"]),
                conditions[fid],
                [classes.index(names[a["category_id"]]) + 1 for a in anns],
                [a["segmentation"] for a in anns],
            )
        )
    return records


def _split_ids(data_split: pd.DataFrame, split: str) -> set[str]:
    return set(data_split.loc[data_split["split"] == split, "frame_id"].astype(str))


def _every_nth(frame_index: pd.DataFrame, frame_ids: set[str], every: dict | None) -> set[str]:
    """Every n-th frame (in frame order) of each condition, ``every`` mapping condition -> n (default 1):
    consecutive frames of one traversal are near-duplicates, so a stride costs little accuracy."""
    if not every:
        return frame_ids
    for cond, n in every.items():
        if not isinstance(n, int) or n < 1:
            raise ValueError(
                f"parameter segmentation.models.<model>.eval_every.{cond} must be an integer >= 1, got {n!r}"
            )
    rows = frame_index[frame_index["frame_id"].astype(str).isin(frame_ids)].sort_values("frame_id")
    keep = set()
    for cond, group in rows.groupby(rows["condition"].fillna("")):
        keep |= set(group["frame_id"].astype(str).iloc[:: int(every.get(cond, 1))])
    return keep


def _test_time(params: dict) -> dict:
    """The model block's ``inference`` settings over their defaults (an unknown key names the block)."""
    from night_pipeline.segmentation.inference import TEST_TIME_DEFAULTS

    where = f"segmentation.models.{params.get('name')}.inference"
    given = checks.with_defaults(TEST_TIME_DEFAULTS, params.get("inference") or {}, where)
    return {k: None if v is None else checks.integer(f"{where}.{k}", v, 1) for k, v in given.items()}


def _input_scale(frame_index: pd.DataFrame, model_params: dict) -> float:
    """The factor the model's transform applies to the frames (min_size / max_size)."""
    h, w = int(frame_index["height"].iloc[0]), int(frame_index["width"].iloc[0])
    return min(model_params["min_size"] / min(h, w), model_params["max_size"] / max(h, w))


@dataclass(frozen=True)
class LabelledFrames:
    """The drive a detector learns from and is tested on: the frame index, the COCO labels (may be
    empty: a drive without labels) and the split."""

    frame_index: pd.DataFrame
    annotations: dict
    data_split: pd.DataFrame


@contextlib.contextmanager
def _weights_named(params: dict) -> Iterator[None]:
    """A checkpoint error of the model's ``pretrained_weights`` under the parameter's full name."""
    from night_pipeline.checkpoints import CheckpointError
    from night_pipeline.segmentation.model import PRETRAINED_PARAMETER

    try:
        yield
    except CheckpointError as err:
        if err.parameter != PRETRAINED_PARAMETER:
            raise
        full = f"segmentation.models.{params['name']}.model.pretrained_weights"
        raise err.for_parameter(full) from err.__cause__


def detector_training_setup(
    frames: LabelledFrames, shared: dict, params: dict
) -> tuple[nn.Module, FrameDataset, TrainConfig]:
    """What :func:`train_segmentation_model` trains: the untrained Mask R-CNN of ``params['model']``
    (initial weights seeded by ``train.seed``), the labelled train frames as its dataset (crops,
    object bias, flips) and the training configuration."""
    import torch

    from night_pipeline.segmentation.data import FrameDataset, Sampling
    from night_pipeline.segmentation.model import build_maskrcnn
    from night_pipeline.segmentation.train import TrainConfig

    classes = list(params["classes"])
    coco_only = ("pretrained_label_set", "coco_version")
    model_params = {k: v for k, v in params["model"].items() if k not in coco_only}
    torch.manual_seed(int(params["train"].get("seed", 0)))  # the initial weights are part of the config
    with _weights_named(params):
        model = build_maskrcnn(classes, **model_params)
    train_cfg = dict(params["train"])
    crop = train_cfg.pop("crop", None)
    object_bias = float(train_cfg.pop("object_bias", 0.75))
    config = TrainConfig(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in train_cfg.items()})
    split = _split_ids(frames.data_split, "train")
    records = _records(frames.frame_index, frames.annotations, classes, shared["raw_root"], split)
    if not records:
        raise ValueError(f"segmentation[{params['name']}]: no labelled frame in the train split")
    scale = _input_scale(frames.frame_index, params["model"])
    sampling = Sampling(hflip=config.hflip, crop=crop, scale=scale, object_bias=object_bias)
    return model, FrameDataset(records, sampling, seed=config.seed), config


def train_segmentation_model(frames: LabelledFrames, shared: dict, params: dict) -> nn.Module:
    """Build the Mask R-CNN of ``params['model']`` and train it on the labelled train frames.

    Checkpoints go to ``<shared.checkpoint_dir>/<params.name>/last.pt`` after every epoch; a rerun
    with the same configuration resumes there.
    """
    from night_pipeline.segmentation.model import build_coco_maskrcnn
    from night_pipeline.segmentation.train import train_detector
    from night_pipeline.training import RunOptions

    classes = list(params["classes"])
    model_params = dict(params["model"])
    label_set = model_params.pop("pretrained_label_set", None)
    version = model_params.pop("coco_version", "v1")
    if label_set == "coco":  # a user's COCO checkpoint, used as it is: inference only
        inference = {k: model_params.get(k) for k in ("box_score_thresh", "box_detections_per_img")}
        with _weights_named(params):
            return build_coco_maskrcnn(
                classes, model_params.get("pretrained_weights"), version, **inference
            ).eval()
    if label_set is not None:
        raise ValueError(
            f"segmentation.models.{params['name']}.model.pretrained_label_set must be null or "
            f"'coco', got {label_set!r}"
        )
    model, dataset, config = detector_training_setup(frames, shared, params)
    if int(config.epochs) == 0:
        return model.eval()
    run = RunOptions(
        checkpoint_dir=Path(shared["checkpoint_dir"]) / params["name"],
        resume=bool(shared.get("resume", True)),
        device=_device(shared),
        progress=bool(shared.get("progress", True)),
    )
    model, history = train_detector(model, dataset, config, run)
    model.night_pipeline_metadata = {"name": params["name"], "history": history, "train_frames": len(dataset)}
    return model


def evaluate_segmentation_model(model: nn.Module, frames: LabelledFrames, shared: dict, params: dict) -> dict:
    """mAP, AP50, AP75 (bbox, segm) overall, per class and per condition on the test split (every
    ``eval_every[condition]``-th frame of it)."""
    frame_index, annotations, data_split = frames.frame_index, frames.annotations, frames.data_split
    from night_pipeline.segmentation.evaluate import evaluate_stream
    from night_pipeline.segmentation.inference import class_labels, predict, test_time_settings

    classes = list(params["classes"])
    split = params.get("eval_split", "test")
    every = params.get("eval_every")
    frame_ids = _every_nth(frame_index, _split_ids(data_split, split), every)
    records = _records(frame_index, annotations, classes, shared["raw_root"], frame_ids)
    with test_time_settings(model, **_test_time(params)):
        predictions = predict(
            model,
            records,
            batch_size=int(params.get("eval_batch_size", 2)),
            device=_device(shared),
            progress=bool(shared.get("progress", True)),
        )
        names = getattr(model, "night_pipeline_label_names", None)
        if names:  # a COCO checkpoint's labels, renumbered as the configured classes
            predictions = (class_labels(r, p, names, classes) for r, p in predictions)
        metrics = evaluate_stream(predictions, classes) if records else {"overall": {"frames": 0}}
    meta = getattr(model, "night_pipeline_metadata", {})
    history = meta.get("history", [])
    return {
        "model": params["name"],
        "split": split,
        "eval_every": dict(every or {}),
        "classes": classes,
        "train_iterations": int(sum(h["steps"] for h in history)),
        "final_loss": round(history[-1]["loss"], 4) if history else None,
        **metrics,
    }


def predict_instances(
    model: nn.Module, frame_index: pd.DataFrame, shared: dict, params: dict
) -> pd.DataFrame:
    """The ``instances`` rows of this model over every frame (empty when the source is ``ground_truth``)."""
    if shared.get("source", "predicted") == "ground_truth":
        return pd.DataFrame(columns=INSTANCE_COLUMNS)
    from night_pipeline.segmentation.inference import predict, prediction_rows, test_time_settings

    names = getattr(model, "night_pipeline_label_names", None) or list(params["classes"])
    threshold = float(params.get("score_threshold", 0.6))
    records = [
        FrameRecord(str(r.frame_id), str(Path(shared["raw_root"]) / r.path), str(r.condition))
        for r in frame_index.itertuples(index=False)
    ]
    rows = []
    # detections below the table's threshold are dropped before the mask head (the slow part)
    with test_time_settings(model, **_test_time(params), score_thresh=threshold):
        for record, pred in predict(
            model,
            records,
            batch_size=int(params.get("eval_batch_size", 2)),
            device=_device(shared),
            progress=bool(shared.get("progress", True)),
        ):
            rows.extend(prediction_rows(record, pred, names, params["name"], threshold))
    return pd.DataFrame(rows, columns=INSTANCE_COLUMNS)


def ground_truth_instances(annotations: dict) -> pd.DataFrame:
    """The canonical annotations in the ``instances`` table's shape (``source='ground_truth'``, score 1)."""
    names = {c["id"]: c["name"] for c in annotations["categories"]}
    images = {im["id"]: im for im in annotations["images"]}
    rows = []
    for a in annotations["annotations"]:
        im = images[a["image_id"]]
        x, y, w, h = a["bbox"]
        counts = a["segmentation"]["counts"]
        if not isinstance(counts, str):
            from night_pipeline.annotation.masks import decode_rle

            counts = encode_rle(decode_rle(a["segmentation"]))["counts"]
        rows.append(
            {
                "frame_id": im["frame_id"],
                "class": names[a["category_id"]],
                "score": 1.0,
                "x0": float(x),
                "y0": float(y),
                "x1": float(x + w),
                "y1": float(y + h),
                "rle": counts,
                "height": int(im["height"]),
                "width": int(im["width"]),
                "source": "ground_truth",
                "model": "ground_truth",
            }
        )
    return pd.DataFrame(rows, columns=INSTANCE_COLUMNS)


def select_instances(annotations: dict, shared: dict, *predicted: pd.DataFrame) -> pd.DataFrame:
    """The ``instances`` table later pipelines read: every model's predictions, or the ground truth."""
    source = shared.get("source", "predicted")
    if source not in SOURCES:
        raise ValueError(f"segmentation.source must be one of {SOURCES}, got {source!r}")
    if source == "ground_truth":
        return ground_truth_instances(annotations)
    tables = [t for t in predicted if len(t)]
    if not tables:
        return pd.DataFrame(columns=INSTANCE_COLUMNS)
    return pd.concat(tables, ignore_index=True)[INSTANCE_COLUMNS]


def collect_segmentation_metrics(shared: dict, *metrics: dict) -> dict:
    """``segmentation_metrics.json``: each model's metrics and which instance source later pipelines use."""
    return {"instances_source": shared.get("source", "predicted"), "models": {m["model"]: m for m in metrics}}
