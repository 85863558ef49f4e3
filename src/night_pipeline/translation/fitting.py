"""Fitting every enabled night-to-day method on the data it declares (``Translator.fits_on``),
converting the test patches and night test frames, and the loss figure (no Kedro). The
``translation`` pipeline's nodes call these, and so can a notebook or a study script."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.frames import read_frame

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from night_pipeline.translation.base import Translator

logger = logging.getLogger(__name__)


def _gray(path: Path) -> np.ndarray:
    return read_frame(path, "gray8")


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


@dataclass(frozen=True)
class TranslationData:
    """What the methods fit on and convert: the patches index (``None``: no patches were cut, e.g.
    a drive without labels) with its ``night | day`` images, the frame pairing, the frame index and
    the split (the protocol's)."""

    patches: pd.DataFrame | None
    patch_pairs: dict
    frame_pairs: pd.DataFrame
    frame_index: pd.DataFrame
    data_split: pd.DataFrame


def _training_data(
    kind: str, run: TranslationData, root: Path, data: dict
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Night and day training images of one kind of ``Translator.fits_on`` (empty when the run has none)."""
    patches, patch_pairs, frame_pairs = run.patches, run.patch_pairs, run.frame_pairs
    frame_index, data_split = run.frame_index, run.data_split
    from night_pipeline.translation.base import FIT_DATA
    from night_pipeline.translation.global_pix2pix import warp_day_onto_night

    if kind not in FIT_DATA:  # a misspelt declaration would otherwise leave its method out silently
        raise ValueError(f"translation: unknown kind of training data {kind!r} (known: {FIT_DATA})")

    paths = frame_index.set_index("frame_id")["path"]
    if kind == "patch_pairs":
        if patches is None:
            return [], []
        return _halves(patch_pairs, patches.loc[patches["split"] == "train", "patch_id"].tolist())
    if kind == "frame_pairs":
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
        return night, day
    if kind == "unpaired_frames":
        splits = data_split.set_index("frame_id")["split"]
        train = frame_index[frame_index["frame_id"].map(splits) == "train"]
        cap = data.get("max_unpaired_frames")
        return tuple(
            [_gray(root / p) for p in _spread(list(train.loc[train["condition"] == c, "path"]), cap)]
            for c in ("night", "day")
        )
    return [], []  # "nothing"


def fit_translators(
    run: TranslationData, params: dict
) -> tuple[dict[str, Translator], dict[str, pd.DataFrame]]:
    """Fit each enabled method on the first kind of data it fits on (``Translator.fits_on``) that
    this run has: paired training patches, whole aligned frame pairs, unpaired frames, or none.

    ``run.patches`` is ``None`` for a drive without labels (no patches were cut), and holds no
    training patch when pairing verified no night frame of the train split. A method whose data
    the run lacks, or a learned one with fewer than ``data.min_training_images`` night training
    images, is left out with a log line (and is absent from the fitted methods). Returns the
    fitted methods and their per-epoch loss tables.
    """
    from night_pipeline.translation.registry import build_translator, configured_method, get_translator_class

    root, patches = Path(params["raw_root"]), run.patches
    data = params.get("data", {})
    minimum = checks.integer("translation.data.min_training_images", data.get("min_training_images", 1), 1)
    if patches is not None and not (patches["split"] == "train").any():
        # e.g. pairing verified no night frame (conf/base_hard): the patch methods are left out
        # below and every other method is still fitted, so the map localizes their inputs
        logger.warning("translation: patches holds no training patch (see patches_report.json)")
    cache: dict[str, tuple[list, list]] = {}
    translators, losses = {}, {}
    for name in params["enabled"]:
        method, settings = configured_method(name, params["methods"])
        cls = get_translator_class(method)
        for kind in cls.fits_on:
            if kind not in cache:
                cache[kind] = _training_data(kind, run, root, data)
            if kind == "nothing" or cache[kind][0]:
                break
        else:
            logger.warning(
                "translation: %s left out: it fits on %s and this run has none",
                name,
                " or ".join(cls.fits_on),
            )
            continue
        night, day = cache[kind]
        if cls.trainable and len(night) < minimum:
            logger.warning(
                "translation: %s left out: %d night training image(s) of %s, fewer than "
                "translation.data.min_training_images (%d)",
                name,
                len(night),
                kind,
                minimum,
            )
            continue
        translator = build_translator(method, settings, params.get("device", "auto"), int(params["seed"]))
        ckpt = Path(params["checkpoint_dir"]) / name if cls.trainable else None
        table = translator.fit(
            night,
            day if kind != "nothing" else None,
            checkpoint_dir=ckpt,
            progress=bool(params.get("progress", True)),
        )
        translators[name] = translator
        if cls.trainable and table is not None and len(table):
            losses[name] = table.assign(method=name)
    return translators, losses


def query_frame_ids(frame_index: pd.DataFrame, data_split: pd.DataFrame, queries: dict | None) -> list[str]:
    """The night frames map_localization queries (``mapping.queries.select_query_frames`` with its
    ``stride`` and ``split``, default every night frame of the test split), paired or not."""
    from night_pipeline.mapping.queries import select_query_frames

    q = dict(queries or {})
    if "place_id" not in data_split:  # the selection carries it along; not needed here
        data_split = data_split.assign(place_id=None)
    frames = select_query_frames(
        frame_index, data_split, day_traversals=[], stride=q.get("stride", 1), split=q.get("split", "test")
    )
    return sorted(frames.loc[frames["condition"] == "night", "frame_id"])


def convert_test_set(
    translators: dict[str, Translator], run: TranslationData, params: dict, queries: dict | None = None
) -> tuple[dict, dict]:
    """Convert the test patches and the night test frames with every fitted method.

    Whole-frame methods convert the frame and the test patches are cut from it, so every method
    is compared on identical pixels; patch methods convert the patches, and their converted frame
    is the night frame with each traffic-sign patch replaced by its converted patch.

    Frames: every method converts the frames with test patches and up to ``data.max_test_frames``
    other night test frames with a verified day pair (the frame matching table scores these).
    A method that maps a night frame by itself (every method but the patch paste: CLAHE, gamma +
    CLAHE, histogram matching, global pix2pix, ToDayGAN) also converts every night frame that
    map_localization queries (:func:`query_frame_ids` with ``queries``, its
    ``map_localization.run.queries``: ``stride``, ``split``), whether or not pairing verified a
    day frame for it, so none of them fails a query as ``input_not_converted``.
    """
    from night_pipeline.translation.registry import configured_method, get_translator_class

    patches, patch_pairs, frame_pairs = run.patches, run.patch_pairs, run.frame_pairs
    frame_index, data_split = run.frame_index, run.data_split
    root = Path(params["raw_root"])
    paths = frame_index.set_index("frame_id")["path"]
    if patches is None:  # a drive without labels: whole frames only
        patches = pd.DataFrame(
            columns=["patch_id", "split", "night_frame_id", "patch_x0", "patch_y0", "size"]
        )
    test = patches[patches["split"] == "test"].sort_values("patch_id")
    with_patches = sorted(test["night_frame_id"].unique())
    others = [
        f
        for f in _frame_pairs(frame_pairs, frame_index, data_split, "test")["night_frame_id"]
        if f not in set(with_patches)
    ]
    frames = sorted(set(with_patches) | set(_spread(others, params.get("data", {}).get("max_test_frames"))))
    whole_frames = sorted(set(frames) | set(query_frame_ids(frame_index, data_split, queries)))
    night_patches, _ = _halves(patch_pairs, test["patch_id"])
    converted_patches, converted_frames = {}, {}
    for name, translator in translators.items():
        cls = get_translator_class(configured_method(name, params["methods"])[0])
        pastes = cls.fits_on == ("patch_pairs",)
        if cls.converts_frames():
            out_frames = {}
            for fid in whole_frames:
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
            # A method learned on sign patches alone converts the signs only: the patches are cut
            # where the verified day pair's homography put the labelled signs, so a frame pairing
            # verified no day frame for has nothing to paste; it keeps to the paired frames (a
            # query of another frame fails as input_not_converted). A global tone or contrast
            # method needs no pair: every queried frame.
            for fid in frames if pastes else whole_frames:
                frame = _gray(root / paths[fid])
                if pastes:
                    for r in test[test["night_frame_id"] == fid].itertuples(index=False):
                        x0, y0, s = int(r.patch_x0), int(r.patch_y0), int(r.size)
                        frame[y0 : y0 + s, x0 : x0 + s] = by_id[r.patch_id]
                else:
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
