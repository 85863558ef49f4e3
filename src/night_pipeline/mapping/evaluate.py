"""Errors of localized queries, and the comparison table of inputs.

A query without a pose has infinite errors: it counts against every threshold and pulls the
median up, as a failure should; its errors *with fallback* are those of hloc's fallback pose (its
top retrieved map frame's), for shares comparable with published ones. Intervals treat *places*
(``place_id`` of the data split) as the independent units, since neighbouring frames of one place
succeed or fail together; with 4 to 24 places they use small-sample cluster methods whose coverage
``tests/evaluation/test_interval_coverage.py`` checks by simulation.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.evaluation.statistics import (
    MIN_WILCOXON_GROUPS,
    Resampling,
    cluster_wilson_interval,
    group_wilcoxon_p,
    grouped_bootstrap_interval,
    paired_share_interval,
)
from night_pipeline.localization.errors import pose_errors, threshold_label
from night_pipeline.mapping.localize import FAILURE_REASONS, NOT_CONVERTED, POSE

if TYPE_CHECKING:
    from matplotlib.figure import Figure

KEYS = ["features", "traversal", "retrieval", "input"]


def pose_error_columns(predicted: pd.DataFrame, truth: pd.DataFrame) -> pd.DataFrame:
    """``translation_error_m`` and ``rotation_error_deg`` of ``predicted`` rows (``pred_*`` pose
    columns) against the true pose of the same row of ``truth``; ``inf`` where there is no pose,
    NaN where there is one but no true pose to score it against."""
    pred = predicted[[f"pred_{c}" for c in POSE]].to_numpy(float)
    true = truth[POSE].to_numpy(float)
    t = np.full(len(pred), np.inf)
    r = np.full(len(pred), np.inf)
    posed, known = np.isfinite(pred).all(1), np.isfinite(true).all(1)
    t[posed & ~known] = r[posed & ~known] = np.nan
    ok = posed & known
    if ok.any():
        t[ok], r[ok] = pose_errors(pred[ok], true[ok])
    return pd.DataFrame({"translation_error_m": t, "rotation_error_deg": r}, index=predicted.index)


def _within(g: pd.DataFrame, metres: float, degrees: float, fallback: bool = False) -> np.ndarray:
    t, r = (
        ("translation_error_with_fallback_m", "rotation_error_with_fallback_deg")
        if fallback
        else ("translation_error_m", "rotation_error_deg")
    )
    return ((g[t] <= metres) & (g[r] <= degrees)).to_numpy(float)


def _slug(name: str) -> str:
    return re.sub(r"[^0-9a-z]+", "_", str(name).lower()).strip("_")


def _paired(g: pd.DataFrame, other: pd.DataFrame, key: str, level: float) -> dict[str, float]:
    """``g``'s successes (``_ok``) minus ``other``'s on the frames both have: the mean difference,
    its interval over places and the Wilcoxon p over places, as ``<key>_*`` columns."""
    both = g.merge(other[["frame_id", "_ok"]], on="frame_id", suffixes=("", "_ref"))
    diff = (both["_ok"] - both["_ok_ref"]).to_numpy(float)
    places = both["place_id"].to_numpy()
    # the t interval alone covers 0.89 at 4 places; the hull with MOVER >= 0.94 (statistics)
    mean, lo, hi = paired_share_interval(
        both["_ok"].to_numpy(float), both["_ok_ref"].to_numpy(float), places, level
    )
    p = group_wilcoxon_p(diff, places, MIN_WILCOXON_GROUPS)
    return {f"{key}_difference": mean, f"{key}_lo": lo, f"{key}_hi": hi, f"{key}_wilcoxon_p": p}


def summarise_localization(
    per_frame: pd.DataFrame,
    *,
    thresholds: Sequence[Sequence[float]],
    references: Sequence[str] = (),
    comparison_threshold: Sequence[float] = (0.5, 5.0),
    feature_reference: str | None = None,
    **bootstrap: Any,
) -> pd.DataFrame:
    """One row per (features, traversal, retrieval, input), ``features`` the map's configuration
    the input was localized against: frames queried, ``images`` (those the input had
    an image of), ``with_truth`` (those with a true pose: the errors, shares and comparisons are
    theirs; a benchmark's queries have none and get counts only), places, ``localized``, failures
    by reason, median errors with intervals resampled by place, the
    share within each threshold with its interval over places
    (:func:`~night_pipeline.evaluation.statistics.cluster_wilson_interval`) and with hloc's
    fallback pose for failed queries (``*_with_fallback``, comparable with published (5 m, 10°)
    shares), and for every input a paired comparison on the same frames against each of
    ``references`` (inputs named in advance): the difference in the share within
    ``comparison_threshold``, its interval over places
    (:func:`~night_pipeline.evaluation.statistics.paired_share_interval`) and a Wilcoxon test over
    places (NaN below :data:`~night_pipeline.evaluation.statistics.MIN_WILCOXON_GROUPS` places,
    where no p below 0.05 is possible); likewise, on another map than ``feature_reference``'s (a
    feature configuration named in advance, e.g. ``sift``), the same input on the same frames
    against that map (``vs_<reference>_features_*``). ``bootstrap``: ``n_boot`` (1000),
    ``confidence`` (0.95), ``seed`` (0); the bootstrap serves the medians only."""
    b = checks.with_defaults(
        {"n_boot": 1000, "confidence": 0.95, "seed": 0}, bootstrap, "map_localization.evaluation"
    )
    level = float(b["confidence"])
    resampling = Resampling(int(b["n_boot"]), level, int(b["seed"]))
    m, d = (float(v) for v in comparison_threshold)
    truth = per_frame["has_truth"].astype(bool) if "has_truth" in per_frame else True
    df = per_frame.assign(_ok=_within(per_frame, m, d), _truth=truth)
    rows = []
    for (features, trav, retrieval, name), all_frames in df.groupby(KEYS, sort=True):
        failed = all_frames["status"] != "localized"
        reasons = all_frames.loc[failed, "reason"].value_counts()
        g = all_frames[all_frames["_truth"]]  # errors and shares: the frames with a true pose only
        row = {
            "features": features,
            "traversal": trav,
            "retrieval": retrieval,
            "input": name,
            "frames": int(len(all_frames)),
            "images": int(len(all_frames) - reasons.get(NOT_CONVERTED, 0)),
            "with_truth": int(len(g)),
            "places": int(g["place_id"].nunique()),
            "localized": int((~failed).sum()),
            "failures": int(failed.sum()),
        }
        for reason in FAILURE_REASONS:
            row[f"failures_{reason}"] = int(reasons.get(reason, 0))
        if not len(g):  # a benchmark's queries: the server holds the truth
            rows.append(row)
            continue
        for col, short in (("translation_error_m", "translation_m"), ("rotation_error_deg", "rotation_deg")):
            med, lo, hi = grouped_bootstrap_interval(g[col], g["place_id"], np.median, resampling)
            row[f"median_{short}"], row[f"median_{short}_lo"], row[f"median_{short}_hi"] = med, lo, hi
        for tm, td in thresholds:
            label = threshold_label(float(tm), float(td))
            share, lo, hi = cluster_wilson_interval(_within(g, tm, td), g["place_id"], level)
            row[label], row[f"{label}_lo"], row[f"{label}_hi"] = share, lo, hi
        for tm, td in thresholds:
            row[f"{threshold_label(float(tm), float(td))}_with_fallback"] = float(
                _within(g, tm, td, fallback=True).mean()
            )
        stratum = (df["traversal"] == trav) & (df["retrieval"] == retrieval) & df["_truth"]
        for ref in references:
            other = df[stratum & (df["features"] == features) & (df["input"] == ref)]
            if len(other):
                row.update(_paired(g, other, "vs_" + _slug(ref), level))
        if feature_reference is not None and features != feature_reference:
            other = df[stratum & (df["features"] == feature_reference) & (df["input"] == name)]
            if len(other):
                row.update(_paired(g, other, f"vs_{_slug(feature_reference)}_features", level))
        rows.append(row)
    return pd.DataFrame(rows)


def cumulative_error_figure(
    per_frame: pd.DataFrame, *, retrieval: str = "global", max_error_m: float = 20.0
) -> Figure:
    """Share of frames localized within a translation error, one curve per input (and map's
    feature configuration, when there are several), one panel per traversal (frames without a pose
    never reach any threshold)."""
    import matplotlib.pyplot as plt

    df = per_frame[per_frame["retrieval"] == retrieval]
    travs = sorted(df["traversal"].unique()) or [""]
    fig, axes = plt.subplots(1, len(travs), figsize=(7.8 * len(travs), 3.8), squeeze=False)
    grid = np.logspace(-2, np.log10(max_error_m), 200)
    for ax, trav in zip(axes[0], travs, strict=True):
        several = df["features"].nunique() > 1
        for (features, name), g in df[df["traversal"] == trav].groupby(["features", "input"], sort=True):
            err = np.sort(g["translation_error_m"].to_numpy(float))
            label = f"{name} ({features})" if several else name
            ax.plot(grid, np.searchsorted(err, grid, side="right") / max(1, len(err)), label=label)
        ax.set_xscale("log")
        ax.set_xlabel("translation error (m)")
        ax.set_ylabel("share of frames within")
        ax.set_ylim(0, 1.02)
        ax.set_title(f"{trav} ({retrieval} retrieval)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    fig.tight_layout()
    return fig


def per_frame_errors(records: pd.DataFrame, frames: pd.DataFrame) -> pd.DataFrame:
    """Localization records (one per query, map and retrieval) joined to their frames (traversal,
    condition, place, true pose), with ``pred_*`` pose columns and the errors."""
    cols = ["frame_id", "traversal", "condition", "place_id", *POSE]
    table = records.rename(columns={c: f"pred_{c}" for c in POSE}).merge(
        frames[cols], on="frame_id", how="left", validate="many_to_one"
    )
    errors = pose_error_columns(table, table)
    # a query without a true pose (a benchmark's: its server holds the truth) is localized all the
    # same; its errors are NaN and the comparison table leaves it out of every error and share
    errors["has_truth"] = np.isfinite(table[POSE].to_numpy(float)).all(axis=1)
    if all(f"fallback_{c}" in table for c in POSE):
        # hloc's answer for a failed query: the pose of its top retrieved map frame
        posed = table[[f"pred_{c}" for c in POSE]].notna().all(axis=1).to_numpy()
        fallback = table[[f"fallback_{c}" for c in POSE]].to_numpy(float)
        either = np.where(posed[:, None], table[[f"pred_{c}" for c in POSE]].to_numpy(float), fallback)
        with_fallback = pose_error_columns(pd.DataFrame(either, columns=[f"pred_{c}" for c in POSE]), table)
        errors["translation_error_with_fallback_m"] = with_fallback["translation_error_m"].to_numpy()
        errors["rotation_error_with_fallback_deg"] = with_fallback["rotation_error_deg"].to_numpy()
    table = table.drop(columns=POSE).join(errors)
    lead = [
        "frame_id",
        "traversal",
        "condition",
        "place_id",
        "features",
        "input",
        "retrieval",
        "status",
        "reason",
    ]
    lead = [c for c in lead if c in table]  # records of one map may have no features column
    return table[lead + [c for c in table.columns if c not in lead]]
