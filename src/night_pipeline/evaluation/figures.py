"""The evaluation's figures: example patches per method, verified counts with the chance floor,
and one patch's verified matches drawn (no Kedro)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np
import pandas as pd

from night_pipeline.evaluation.matching import draw_matches, make_orb
from night_pipeline.evaluation.scoring import NIGHT_INPUT, as_gray
from night_pipeline.translation.compose import by_method

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def plot_patch_grid(
    patch_scores: pd.DataFrame, converted_patches: dict, patch_pairs: dict, params: dict
) -> Figure:
    """Example test patches: night | each method | day."""
    import matplotlib.pyplot as plt

    methods = [m for m in params["method_order"] if m in set(patch_scores["method"]) and m != NIGHT_INPUT]
    ids = list(dict.fromkeys(patch_scores.drop_duplicates("object_id")["patch_id"]))[
        : int(params["grid_rows"])
    ]
    per_method = by_method(converted_patches)
    cols = ["night"] + methods + ["day"]
    fig, axes = plt.subplots(len(ids), len(cols), figsize=(1.6 * len(cols), 1.6 * len(ids)), squeeze=False)
    for i, pid in enumerate(ids):
        pair = as_gray(patch_pairs[pid])
        s = pair.shape[0]
        images = [pair[:, :s]] + [as_gray(per_method[m][pid]) for m in methods] + [pair[:, s:]]
        for j, img in enumerate(images):
            ax = axes[i, j]
            ax.imshow(img, cmap="gray", vmin=0, vmax=255)
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(cols[j], fontsize=7)
    fig.tight_layout()
    return fig


def plot_verified_counts(matching_table: pd.DataFrame) -> Figure:
    """Mean verified counts with intervals, and each method's chance floor."""
    import matplotlib.pyplot as plt

    t = matching_table
    fig, ax = plt.subplots(figsize=(7, 3.5))
    x = np.arange(len(t))
    err = np.vstack(
        [
            t["aligned_matches"] - t["aligned_matches_ci_low"],
            t["aligned_matches_ci_high"] - t["aligned_matches"],
        ]
    )
    ax.bar(x, t["aligned_matches"], yerr=err, capsize=3, color="#4878a8", label="verified matches")
    ax.scatter(x, t["chance_aligned_matches"], color="#c44e52", marker="_", s=400, label="chance floor")
    ax.set_xticks(x, t["method"], rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("mean verified ORB matches per patch")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_example_matches(
    patch_scores: pd.DataFrame, converted_patches: dict, patch_pairs: dict, params: dict
) -> Figure:
    """One test patch of the proposed method with its verified matches to the day patch drawn."""
    import matplotlib.pyplot as plt

    proposed = params["proposed_method"]
    methods = by_method(converted_patches)
    s = patch_scores[patch_scores["method"] == (proposed if proposed in methods else NIGHT_INPUT)]
    pid = s.sort_values("aligned_matches", ascending=False)["patch_id"].iloc[len(s) // 2]
    pair = as_gray(patch_pairs[pid])
    size = pair.shape[0]
    query = as_gray(methods[proposed][pid]) if proposed in methods else pair[:, :size]
    drawn = draw_matches(query, pair[:, size:], make_orb(params["orb"]), float(params["tolerance_px"]))
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.imshow(cv2.cvtColor(drawn, cv2.COLOR_BGR2RGB))
    ax.set_title(f"{pid}: verified matches, converted (left) vs day (right)", fontsize=8)
    ax.axis("off")
    fig.tight_layout()
    return fig
