"""The masking study's steps (no Kedro): the pose frames, the UT and MT regressors, their
test poses, the baselines, the error tables and figures, and the saliency maps. Each takes the
tables and models of the step before and one ``params`` dict (the ``localization.regressor``
block with ``image_root`` and the blocks the step reads, see
:func:`night_pipeline.localization.settings.regressor_params`): the ``localization`` pipeline's
nodes call these, and so can a notebook or a study script.

The study's four combinations: a regressor trained on unmasked (UT) or masked (MT) frames, tested
on unmasked (UT) or masked (MT) frames, written ``<train>/<test>`` (``UT/MT``: trained unmasked,
tested masked). Two models per backbone serve the four combinations and every test traversal.
Modules that need torch, torchvision or captum are imported inside the functions that use them,
so registering the pipelines (every ``kedro`` command) imports none of them.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from night_pipeline.incremental import reads
from night_pipeline.ingestion.sources import POSE_COLUMNS
from night_pipeline.localization.baselines import global_descriptor, mean_pose, nearest_neighbour
from night_pipeline.localization.errors import pose_errors, pose_targets
from night_pipeline.localization.plots import box_figure, cdf_figure, fraction_bins_figure, saliency_figure
from night_pipeline.localization.settings import (
    bootstrap_settings,
    frame_inputs,
    lazy,
    load_models,
    thresholds,
    train_config,
)
from night_pipeline.localization.stats import summarise_errors
from night_pipeline.masking.masks import FRACTION_BINS, fraction_bin

if TYPE_CHECKING:
    from torch import nn


log = logging.getLogger(__name__)
MASKINGS = ("UT", "MT")
PRED_COLUMNS = [f"pred_{c}" for c in POSE_COLUMNS]
BASELINES = ("mean pose", "nearest neighbour")


def _label(backbone: str, train_masking: str, test_masking: str) -> str:
    return f"{backbone} {train_masking}/{test_masking}"


# ----------------------------------------------------------------------------------------- nodes
def select_pose_frames(frame_index: pd.DataFrame, mask_stats: pd.DataFrame, params: dict) -> pd.DataFrame:
    """Frames of the training and test traversals (``localization.frames.train_traversals`` /
    ``test_traversals``) with a ``role`` column (train | test) and the whole-frame masked fraction.

    ``localization.frames.test_stride`` keeps every n-th frame of each test traversal (1: all). Fails
    naming the traversal when one is absent, and the frames when a pose or a mask is missing.
    """
    train, test = list(params["train_traversals"]), list(params["test_traversals"])
    if set(train) & set(test):
        raise ValueError(
            f"localization: traversal(s) {sorted(set(train) & set(test))} are both train and test"
        )
    known = set(frame_index["traversal"])
    absent = [t for t in train + test if t not in known]
    if absent:
        raise ValueError(
            f"localization: traversal(s) {absent} named in params are not in frame_index "
            f"(it has {sorted(known)})"
        )
    frames = frame_index[frame_index["traversal"].isin(train + test)].copy()
    frames["role"] = np.where(frames["traversal"].isin(train), "train", "test")
    pose_targets(frames)  # raises on frames without a pose
    fractions = (
        mask_stats.set_index("frame_id")["masked_fraction"] if len(mask_stats) else pd.Series(dtype=float)
    )
    missing = sorted(set(frames["frame_id"]) - set(fractions.index))
    if missing:
        raise ValueError(
            f"localization: {len(missing)} frame(s) have no entry in mask_stats, e.g. {missing[:5]}"
        )
    frames["frame_masked_fraction"] = frames["frame_id"].map(fractions).astype(float)
    order = {t: i for i, t in enumerate(train + test)}
    frames = frames.sort_values(
        ["traversal", "seq"], key=lambda s: s.map(order) if s.name == "traversal" else s
    )
    cols = [
        "frame_id",
        "traversal",
        "condition",
        "role",
        "camera",
        "path",
        "seq",
        *POSE_COLUMNS,
        "frame_masked_fraction",
    ]
    frames = frames[[c for c in cols if c in frames.columns]].reset_index(drop=True)
    stride = max(1, int(params.get("test_stride", 1)))
    if stride > 1:
        position = frames.groupby("traversal").cumcount()
        frames = frames[(frames["role"] == "train") | (position % stride == 0)].reset_index(drop=True)
    return frames


def train_pose_models(
    pose_frames: pd.DataFrame, dynamic_masks: Mapping, channel_statistics: dict, params: dict, masked: bool
) -> dict[str, Callable[[], nn.Module]]:
    """One regressor per ``localization.regressor.backbones`` trained on the training frames, unmasked
    (UT) or masked (MT). Checkpoints every epoch under ``checkpoint_dir/<backbone>_<UT|MT>``.
    Returns ``{backbone: loader}`` for the partitioned model dataset."""
    import torch

    from night_pipeline.localization.data import FrameSource, PoseFrameDataset
    from night_pipeline.localization.regressor import build_pose_regressor
    from night_pipeline.localization.train import train_regressor
    from night_pipeline.training import RunOptions

    tag = "MT" if masked else "UT"
    train = pose_frames[pose_frames["role"] == "train"]
    source = FrameSource(params.get("image_root"), masks=dynamic_masks)
    inputs = frame_inputs(params, channel_statistics, masked)
    dataset = PoseFrameDataset(train, source, inputs, train=True, seed=int(params.get("seed", 0)))
    config = train_config(params)
    m = params.get("model", {})
    offset = mean_pose(dataset.poses).tolist() if m.get("init_output_to_mean_pose", True) else None
    scale = None
    if m.get("scale_output_to_training_spread", False):
        floor = np.array(
            [float(m.get("min_position_scale", 1.0))] * 3 + [float(m.get("min_rotation_scale", 0.05))] * 4
        )
        scale = np.maximum(dataset.poses.std(axis=0), floor).tolist()
    models = {}
    for backbone in params["backbones"]:
        torch.manual_seed(config.seed)
        checkpoint = (params.get("checkpoints") or {}).get(backbone)
        if checkpoint:  # replaced in place, it re-runs this node (the incremental runner fingerprints it)
            reads.declare(checkpoint)
        model = build_pose_regressor(
            backbone,
            in_channels=dataset.channels,
            fc_units=int(m.get("fc_units", 2048)),
            dropout=float(m.get("dropout", 0.12)),
            bn_momentum=float(m.get("bn_momentum", 0.01)),
            checkpoint=checkpoint,
            output_offset=offset,
            output_scale=scale,
        )
        ckpt_dir = (
            Path(params["checkpoint_dir"]) / f"{backbone}_{tag}" if params.get("checkpoint_dir") else None
        )
        run = RunOptions(
            checkpoint_dir=ckpt_dir,
            resume=bool(params.get("resume", True)),
            device=params.get("device", "auto"),
            progress=bool(params.get("progress", True)),
        )
        model, loss_fn, history = train_regressor(model, dataset, config, run, name=f"{backbone} {tag}")
        model.night_pipeline_metadata = {
            "backbone": backbone,
            "train_masking": tag,
            "history": history,
            "s_x": float(loss_fn.s_x.detach()),
            "s_q": float(loss_fn.s_q.detach()),
            "train_frames": len(dataset),
        }
        models[backbone] = lazy(model)
    return models


def predict_test_poses(
    pose_models: Mapping[str, Mapping],
    pose_frames: pd.DataFrame,
    dynamic_masks: Mapping,
    channel_statistics: dict,
    params: dict,
) -> pd.DataFrame:
    """Poses of every test frame by each model of ``pose_models`` (``{"UT": ..., "MT": ...}``, each
    ``{backbone: model}``), on unmasked and masked inputs."""
    from night_pipeline.localization.data import FrameSource, PoseFrameDataset
    from night_pipeline.localization.train import predict_poses

    test = pose_frames[pose_frames["role"] == "test"].reset_index(drop=True)
    bs = int(params.get("eval", {}).get("batch_size", 32))
    device, progress = params.get("device", "auto"), bool(params.get("progress", True))
    rows = []
    source = FrameSource(params.get("image_root"), masks=dynamic_masks)
    dataset = PoseFrameDataset(test, source, frame_inputs(params, channel_statistics))
    for test_tag in MASKINGS:
        dataset.masked = test_tag == "MT"  # one dataset: the resized frames are cached once
        for train_tag, partitions in ((tag, pose_models[tag]) for tag in MASKINGS):
            for backbone, model in load_models(partitions).items():
                label = f"{_label(backbone, train_tag, test_tag)} inference"
                pred, frac = predict_poses(model, dataset, bs, device, label if progress else None)
                table = test[["frame_id", "traversal", "condition"]].copy()
                table["backbone"], table["train_masking"], table["test_masking"] = (
                    backbone,
                    train_tag,
                    test_tag,
                )
                table["masked_fraction"] = frac
                table[PRED_COLUMNS] = pred
                rows.append(table)
    return pd.concat(rows, ignore_index=True)


def predict_baseline_poses(pose_frames: pd.DataFrame, params: dict) -> pd.DataFrame:
    """The mean training pose, and the pose of the nearest training frame (global descriptor), for
    every test frame (``params``: ``baselines`` and ``image_root``)."""
    from night_pipeline.localization.data import FrameInputs, FrameSource, PoseFrameDataset

    train = pose_frames[pose_frames["role"] == "train"].reset_index(drop=True)
    test = pose_frames[pose_frames["role"] == "test"].reset_index(drop=True)
    size = tuple(int(s) for s in params.get("baselines", {}).get("descriptor_size", (16, 12)))

    def descriptors(frames: pd.DataFrame) -> np.ndarray:
        ds = PoseFrameDataset(frames, FrameSource(params.get("image_root")), FrameInputs(cache=False))
        return np.stack([global_descriptor(ds.read(i), size) for i in range(len(ds))])

    train_poses = pose_targets(train)
    mp = mean_pose(train_poses)
    best, sim = nearest_neighbour(descriptors(train), descriptors(test))
    out = []
    for method, poses, extra in (
        ("mean pose", np.repeat(mp[None], len(test), 0), {}),
        (
            "nearest neighbour",
            train_poses[best],
            {"neighbour_frame_id": train["frame_id"].to_numpy()[best], "similarity": sim},
        ),
    ):
        table = test[["frame_id", "traversal", "condition"]].copy()
        table["method"] = method
        table[PRED_COLUMNS] = poses
        for k, v in extra.items():
            table[k] = v
        out.append(table)
    return pd.concat(out, ignore_index=True)


def evaluate_poses(
    pose_predictions: pd.DataFrame,
    pose_baseline_predictions: pd.DataFrame,
    pose_frames: pd.DataFrame,
    params: dict,
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Per-frame errors, the study's table (median/mean translation and rotation error with
    bootstrap intervals, per test traversal, combination and backbone, beside both baselines) and
    the errors grouped by the masked fraction of the input crop."""
    truth = pose_frames.set_index("frame_id")[POSE_COLUMNS]
    reg = pose_predictions.copy()
    reg["method"] = "regressor"
    reg["combination"] = reg["train_masking"] + "/" + reg["test_masking"]
    reg["label"] = [
        _label(b, tr, te)
        for b, tr, te in zip(reg["backbone"], reg["train_masking"], reg["test_masking"], strict=True)
    ]
    base = pose_baseline_predictions.copy()
    fractions = (
        reg[reg["test_masking"] == "UT"].drop_duplicates("frame_id").set_index("frame_id")["masked_fraction"]
    )
    base["masked_fraction"] = base["frame_id"].map(fractions)
    base["combination"] = base["label"] = base["method"]
    errors = pd.concat([reg, base], ignore_index=True)
    gt = truth.loc[errors["frame_id"]].to_numpy(float)
    t, r = pose_errors(errors[PRED_COLUMNS].to_numpy(float), gt)
    errors["translation_error_m"], errors["rotation_error_deg"] = t, r
    errors["fraction_bin"] = [fraction_bin(f) if np.isfinite(f) else None for f in errors["masked_fraction"]]
    boot, thr = bootstrap_settings(params), thresholds(params)
    rows, bins = [], []
    keys = [
        "traversal",
        "condition",
        "method",
        "backbone",
        "train_masking",
        "test_masking",
        "combination",
        "label",
    ]
    for key, group in errors.groupby(keys, dropna=False, sort=False):
        info = dict(zip(keys, key, strict=True))
        rows.append(
            {
                **info,
                **summarise_errors(
                    group["translation_error_m"].to_numpy(),
                    group["rotation_error_deg"].to_numpy(),
                    boot,
                    thresholds=thr,
                ),
            }
        )
        for *_, label in FRACTION_BINS:
            g = group[group["fraction_bin"] == label]
            bins.append(
                {
                    **info,
                    "fraction_bin": label,
                    "frames": len(g),
                    "median_translation_error_m": float(g["translation_error_m"].median())
                    if len(g)
                    else np.nan,
                    "mean_translation_error_m": float(g["translation_error_m"].mean()) if len(g) else np.nan,
                    "median_rotation_error_deg": float(g["rotation_error_deg"].median())
                    if len(g)
                    else np.nan,
                    "mean_rotation_error_deg": float(g["rotation_error_deg"].mean()) if len(g) else np.nan,
                }
            )
    table = pd.DataFrame(rows).rename(columns={"traversal": "test_traversal"})
    by_bin = pd.DataFrame(bins).rename(columns={"traversal": "test_traversal"})
    errors = errors.rename(columns={"traversal": "test_traversal"})
    errors[[f"true_{c}" for c in POSE_COLUMNS]] = gt
    return errors, table, by_bin


def plot_pose_errors(
    pose_errors: pd.DataFrame, pose_errors_by_masked_fraction: pd.DataFrame, params: dict
) -> dict:
    """CDFs, notched box plots and masked-fraction bars per test traversal (``<kind>_<traversal>.png``)."""
    figures = {}
    for trav, group in pose_errors.groupby("test_traversal", sort=False):
        figures[f"cdf_{trav}.png"] = cdf_figure(group, f"pose error CDF — test {trav}")
        figures[f"box_{trav}.png"] = box_figure(group, f"pose errors — test {trav}")
        bins = pose_errors_by_masked_fraction[
            (pose_errors_by_masked_fraction["test_traversal"] == trav)
            & (pose_errors_by_masked_fraction["method"] == "regressor")
        ]
        figures[f"masked_fraction_{trav}.png"] = fraction_bins_figure(
            bins, f"median error by masked-pixel fraction — test {trav}"
        )
    return figures


def _saliency_frames(test: pd.DataFrame, n: int, prefer: str | None) -> pd.DataFrame:
    """``n`` test frames spread evenly over the (preferred) test traversal, those with the largest
    masked fraction first among ties so the maps show what masking changes."""
    pool = test[test["traversal"] == prefer] if prefer and (test["traversal"] == prefer).any() else test
    if n <= 0 or not len(pool):
        return pool.iloc[0:0]
    picks = np.unique(np.linspace(0, len(pool) - 1, n).round().astype(int))
    return pool.iloc[picks]


def compute_saliency(
    pose_models: Mapping[str, Mapping],
    pose_frames: pd.DataFrame,
    dynamic_masks: Mapping,
    channel_statistics: dict,
    params: dict,
) -> tuple[dict, dict]:
    from night_pipeline.localization.data import FrameSource, PoseFrameDataset
    from night_pipeline.localization.saliency import TARGETS, PoseScalar, SaliencyConfig, attribute

    s = params.get("saliency", {})
    test = pose_frames[pose_frames["role"] == "test"].reset_index(drop=True)
    chosen = _saliency_frames(test, int(s.get("frames", 2)), s.get("traversal"))
    train_poses = pose_targets(pose_frames[pose_frames["role"] == "train"])
    reference = train_poses[:, :3].mean(0)
    figures, report = (
        {},
        {
            "targets": list(s.get("targets", TARGETS)),
            "n_steps": int(s.get("n_steps", 40)),
            "nt_samples": int(s.get("nt_samples", 35)),
            "noise_fraction": float(s.get("noise_fraction", 0.1)),
            "baseline": "black image before standardisation ((0 - mean) / std per channel)",
            "position_scalar": "<x_hat - x_train_mean, unit(x_true - x_train_mean)>",
            "rotation_scalar": "<q_hat/|q_hat|, q_true> (sign of q_true matched to the prediction)",
            "maps": [],
        },
    )
    config = SaliencyConfig(
        report["n_steps"], report["nt_samples"], report["noise_fraction"],
        int(s.get("internal_batch_size", 32)), int(params.get("seed", 0)),
    )
    for train_tag, partitions in ((tag, pose_models[tag]) for tag in MASKINGS):
        source = FrameSource(params.get("image_root"), masks=dynamic_masks)
        inputs = frame_inputs(params, channel_statistics, masked=train_tag == "MT")
        dataset = PoseFrameDataset(chosen, source, inputs)
        for backbone, model in load_models(partitions).items():
            for i in range(len(dataset)):
                item = dataset[i]
                fid = dataset.frame_ids[i]
                maps = {}
                for target in report["targets"]:
                    scalar = PoseScalar(model, target, dataset.poses[i], reference)
                    device = params.get("device", "auto")
                    res = attribute(scalar, item["image"], dataset.black_value(), config, device)
                    maps[target] = res.saliency
                    report["maps"].append(
                        {
                            "frame_id": fid,
                            "backbone": backbone,
                            "train_masking": train_tag,
                            "target": target,
                            "output": res.output,
                            "baseline_output": res.baseline_output,
                            "convergence_delta_abs_mean": res.delta_abs_mean,
                            "convergence_delta_abs_max": res.delta_abs_max,
                            "convergence_delta_relative": res.delta_relative,
                        }
                    )
                image, mask = dataset.load_resized(i)
                top = (image.shape[0] - dataset.crop) // 2
                left = (image.shape[1] - dataset.crop) // 2
                window = (slice(top, top + dataset.crop), slice(left, left + dataset.crop))
                figures[f"{fid}_{backbone}_{train_tag}.png"] = saliency_figure(
                    image[window],
                    maps,
                    f"{fid} — {backbone} {train_tag} (input {train_tag})",
                    None if mask is None else mask[window],
                )
    return figures, report
