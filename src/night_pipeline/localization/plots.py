"""Figures of the pose-regression study (matplotlib ``Figure`` objects, no global pyplot state)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from night_pipeline.masking.masks import FRACTION_BINS

if TYPE_CHECKING:
    from matplotlib.figure import Figure

ERRORS = (("translation_error_m", "translation error (m)"), ("rotation_error_deg", "rotation error (deg)"))


def _labels(errors: pd.DataFrame) -> list[str]:
    return list(dict.fromkeys(errors["label"]))


def cdf_figure(errors: pd.DataFrame, title: str) -> Figure:
    """Cumulative distributions of translation and rotation error, one line per method."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.2), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, (col, name) in zip(axes, ERRORS, strict=True):
        for label in _labels(errors):
            v = np.sort(errors.loc[errors["label"] == label, col].to_numpy(float))
            if len(v):
                ax.step(
                    v,
                    np.arange(1, len(v) + 1) / len(v),
                    where="post",
                    label=label,
                    linestyle="--" if label in ("mean pose", "nearest neighbour") else "-",
                )
        ax.set_xlabel(name)
        ax.set_ylabel("share of frames")
        ax.set_xscale("symlog", linthresh=1.0)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(title)
    return fig


def box_figure(errors: pd.DataFrame, title: str) -> Figure:
    """Notched box plots of translation and rotation error per method."""
    from matplotlib.figure import Figure

    labels = _labels(errors)
    fig = Figure(figsize=(max(8, 1.2 * len(labels) * 2), 4.5), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, (col, name) in zip(axes, ERRORS, strict=True):
        data = [errors.loc[errors["label"] == lab, col].to_numpy(float) for lab in labels]
        ax.boxplot(data, notch=True, tick_labels=labels, showfliers=False)
        ax.set_ylabel(name)
        ax.tick_params(axis="x", labelrotation=45, labelsize=7)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(title)
    return fig


def fraction_bins_figure(by_bin: pd.DataFrame, title: str) -> Figure:
    """Median errors per masked-fraction bin (the study's bins), one group of bars per bin."""
    from matplotlib.figure import Figure

    bins = [label for *_, label in FRACTION_BINS]
    labels = list(dict.fromkeys(by_bin["label"]))
    fig = Figure(figsize=(11, 4.2), layout="constrained")
    axes = fig.subplots(1, 2)
    width = 0.8 / max(len(labels), 1)
    for ax, (col, name) in zip(axes, ERRORS, strict=True):
        for k, lab in enumerate(labels):
            rows = by_bin[by_bin["label"] == lab].set_index("fraction_bin")
            vals = [rows.at[b, f"median_{col}"] if b in rows.index else np.nan for b in bins]
            ax.bar(np.arange(len(bins)) + k * width, vals, width, label=lab)
        ax.set_xticks(np.arange(len(bins)) + 0.4 - width / 2, bins)
        ax.set_xlabel("masked pixels of the input crop")
        ax.set_ylabel(f"median {name}")
        ax.grid(alpha=0.3, axis="y")
    axes[0].legend(fontsize=7)
    fig.suptitle(title)
    return fig


def saliency_figure(
    image: np.ndarray, maps: dict[str, np.ndarray], title: str, mask: np.ndarray | None = None
) -> Figure:
    """The input crop (unstandardised, dynamic mask outlined) and one saliency map per target."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.2 * (1 + len(maps)), 3.4), layout="constrained")
    axes = fig.subplots(1, 1 + len(maps))
    shown = image if image.ndim == 2 else image[..., ::-1]  # BGR -> RGB for display
    axes[0].imshow(shown, cmap="gray")
    if mask is not None and mask.any():
        axes[0].contour(mask.astype(float), levels=[0.5], colors="red", linewidths=0.8)
    axes[0].set_title("input crop")
    for ax, (name, m) in zip(axes[1:], maps.items(), strict=True):
        ax.imshow(shown, cmap="gray", alpha=0.5)
        hi = np.quantile(m, 0.99) if np.any(m > 0) else 1.0
        ax.imshow(np.clip(m / max(hi, 1e-12), 0, 1), cmap="inferno", alpha=0.7)
        ax.set_title(name)
    for ax in axes:
        ax.axis("off")
    fig.suptitle(title, fontsize=9)
    return fig
