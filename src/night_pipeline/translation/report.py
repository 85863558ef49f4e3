"""Figures of the translators' training: the per-epoch loss table as curves."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402


def loss_curve_figure(table: pd.DataFrame, title: str = "") -> Figure:
    """Every ``loss*`` column of a loss table against the epoch, and the learning rate on a second axis."""
    fig, ax = plt.subplots(figsize=(7, 4))
    loss_cols = [c for c in table.columns if c.startswith("loss")]
    if table.empty or "epoch" not in table or not loss_cols:
        ax.text(0.5, 0.5, "no training epochs", ha="center", va="center", transform=ax.transAxes)
    else:
        for col in loss_cols:
            ax.plot(table["epoch"], table[col], marker="o", ms=3, label=col)
        ax.set_yscale("log" if (table[loss_cols] > 0).all().all() else "linear")
        if "lr" in table:
            ax2 = ax.twinx()
            ax2.plot(table["epoch"], table["lr"], color="grey", ls="--", label="lr")
            ax2.set_ylabel("learning rate")
            ax2.set_ylim(bottom=0)
        ax.legend(fontsize=7, loc="upper right")
    ax.set_xlabel("epoch")
    ax.set_ylabel("mean loss over the epoch")
    ax.set_title(title)
    fig.tight_layout()
    return fig
