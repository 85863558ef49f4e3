"""Nodes of the ``translation`` pipeline: fit every enabled method on its training data,
convert the test patches and the night test frames, and plot the loss curves. The methods
(torch) are imported inside the nodes: registering the pipelines does not import torch."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np
import pandas as pd

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from night_pipeline.translation.base import Translator

FRAME_METHODS = ("global_pix2pix", "todaygan")  # convert whole frames; patches are cut from them


def _gray(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise FileNotFoundError(f"frame {path} cannot be read")
    return img


def _halves(patch_pairs: dict, ids) -> tuple[list[np.ndarray], list[np.ndarray]]:
    night, day = [], []
    for pid in ids:
        pair = patch_pairs[pid]() if callable(patch_pairs[pid]) else patch_pairs[pid]
        s = pair.shape[0]
        night.append(np.ascontiguousarray(pair[:, :s]))
        day.append(np.ascontiguousarray(pair[:, s:]))
    return night, day


def _spread(items: list, n: int | None) -> list:
    """At most ``n`` items evenly spread along the list (deterministic)."""
    if not n or len(items) <= n:
        return list(items)
    return [items[i] for i in np.linspace(0, len(items) - 1, int(n)).round().astype(int)]


def _frame_pairs(
    frame_pairs: pd.DataFrame, frame_index: pd.DataFrame, data_split: pd.DataFrame, split: str
) -> pd.DataFrame:
    splits = data_split.set_index("frame_id")["split"]
    verified = frame_pairs[frame_pairs["status"] == "verified"].copy()
    verified["split"] = verified["night_frame_id"].map(splits)
    return verified[verified["split"] == split].sort_values("night_frame_id")


def fit_translators(
    patches: pd.DataFrame,
    patch_pairs: dict,
    frame_pairs: pd.DataFrame,
    frame_index: pd.DataFrame,
    data_split: pd.DataFrame,
    params: dict,
) -> tuple[dict[str, Translator], dict[str, pd.DataFrame]]:
    """Fit each enabled method on the data it needs: paired training patches (patch pix2pix and
    the methods without a GAN), whole aligned frame pairs (global pix2pix), unpaired day and
    night frames (ToDayGAN-style). Returns the fitted methods and their per-epoch loss tables."""
    from night_pipeline.translation.global_pix2pix import warp_day_onto_night
    from night_pipeline.translation.registry import build_translator, get_translator_class

    root = Path(params["raw_root"])
    data = params.get("data", {})
    paths = frame_index.set_index("frame_id")["path"]
    train_ids = patches.loc[patches["split"] == "train", "patch_id"].tolist()
    if not train_ids:
        raise ValueError("patches holds no training patch: nothing to fit (see patches_report.json)")
    night_p, day_p = _halves(patch_pairs, train_ids)
    translators, losses = {}, {}
    for name in params["enabled"]:
        cls = get_translator_class(name)
        translator = build_translator(
            name, params["methods"].get(name, {}), params.get("device", "auto"), int(params["seed"])
        )
        if name == "global_pix2pix":
            rows = _spread(
                list(_frame_pairs(frame_pairs, frame_index, data_split, "train").itertuples()),
                data.get("max_frame_pairs"),
            )
            night, day = [], []
            for r in rows:
                n = _gray(root / paths[r.night_frame_id])
                d, valid = warp_day_onto_night(_gray(root / paths[r.day_frame_id]), r.homography, n.shape)
                night.append(np.where(valid, n, 0).astype(np.uint8))
                day.append(d)
        elif name == "todaygan":
            splits = data_split.set_index("frame_id")["split"]
            train = frame_index[frame_index["frame_id"].map(splits) == "train"]
            cap = data.get("max_unpaired_frames")
            night = [
                _gray(root / p) for p in _spread(list(train.loc[train["condition"] == "night", "path"]), cap)
            ]
            day = [
                _gray(root / p) for p in _spread(list(train.loc[train["condition"] == "day", "path"]), cap)
            ]
        else:
            night, day = night_p, day_p
        ckpt = Path(params["checkpoint_dir"]) / name if cls.trainable else None
        table = translator.fit(night, day, checkpoint_dir=ckpt, progress=bool(params.get("progress", True)))
        translators[name] = translator
        if cls.trainable and table is not None and len(table):
            losses[name] = table.assign(method=name)
    return translators, losses


def convert_test_set(
    translators: dict[str, Translator],
    patches: pd.DataFrame,
    patch_pairs: dict,
    frame_pairs: pd.DataFrame,
    frame_index: pd.DataFrame,
    data_split: pd.DataFrame,
    params: dict,
) -> tuple[dict, dict]:
    """Convert the test patches and the night test frames with every fitted method.

    Whole-frame methods convert the frame and the test patches are cut from it, so every method
    is compared on identical pixels; patch methods convert the patches, and their converted frame
    is the night frame with each traffic-sign patch replaced by its converted patch.
    """
    root = Path(params["raw_root"])
    paths = frame_index.set_index("frame_id")["path"]
    test = patches[patches["split"] == "test"].sort_values("patch_id")
    with_patches = sorted(test["night_frame_id"].unique())
    others = [
        f
        for f in _frame_pairs(frame_pairs, frame_index, data_split, "test")["night_frame_id"]
        if f not in set(with_patches)
    ]
    frames = sorted(set(with_patches) | set(_spread(others, params.get("data", {}).get("max_test_frames"))))
    night_patches, _ = _halves(patch_pairs, test["patch_id"])
    converted_patches, converted_frames = {}, {}
    for name, translator in translators.items():
        if name in FRAME_METHODS:
            out_frames = {}
            for fid in frames:
                out_frames[fid] = translator.convert([_gray(root / paths[fid])])[0]
            for r in test.itertuples(index=False):
                x0, y0, s = int(r.patch_x0), int(r.patch_y0), int(r.size)
                converted_patches[f"{name}/{r.patch_id}"] = out_frames[r.night_frame_id][
                    y0 : y0 + s, x0 : x0 + s
                ]
        else:
            out = translator.convert(night_patches) if night_patches else []
            by_id = dict(zip(test["patch_id"], out, strict=True))
            for pid, img in by_id.items():
                converted_patches[f"{name}/{pid}"] = img
            out_frames = {}
            for fid in frames:
                frame = _gray(root / paths[fid])
                if name == params.get("proposed_method", "patch_pix2pix"):
                    # the proposed method converts the signs only: the rest of the night frame stays
                    for r in test[test["night_frame_id"] == fid].itertuples(index=False):
                        x0, y0, s = int(r.patch_x0), int(r.patch_y0), int(r.size)
                        frame[y0 : y0 + s, x0 : x0 + s] = by_id[r.patch_id]
                else:  # a global tone or contrast method applies to the whole frame
                    frame = translator.convert([frame])[0]
                out_frames[fid] = frame
        for fid, img in out_frames.items():
            converted_frames[f"{name}/{fid}"] = img
    return converted_patches, converted_frames


def plot_translation_losses(translation_losses: dict) -> Figure:
    """Per-epoch losses of every trained method, one panel each."""
    import matplotlib.pyplot as plt

    tables = {k: (v() if callable(v) else v) for k, v in sorted(translation_losses.items())}
    fig, axes = plt.subplots(1, max(1, len(tables)), figsize=(4.2 * max(1, len(tables)), 3), squeeze=False)
    for ax, (name, table) in zip(axes[0], tables.items(), strict=False):
        for col in [c for c in table.columns if c.startswith("loss")]:
            ax.plot(table["epoch"], table[col], marker="o", ms=3, label=col)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("epoch")
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
