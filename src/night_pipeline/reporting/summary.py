"""The findings a report opens with: one sentence per question, numbers rounded to what they carry.

Each function takes one stage's result (the dicts and tables the pipelines write) and returns a
sentence, or ``None`` when that result is absent (a stage left out), so the summary lists only
what was measured.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import pandas as pd

NIGHT_INPUT = "night_input"


def rounded(value: float) -> str:
    """Rounded for reading: 2 decimals below 10, 1 below 100, whole numbers above."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    value = float(value)
    if abs(value) >= 100:
        return f"{value:.0f}"
    return f"{value:.1f}" if abs(value) >= 10 else f"{value:.2f}"


def per_protocol(finding, table: pd.DataFrame | None, *args, label: str = "") -> list[str | None]:
    """``finding`` of each protocol's rows, named by protocol and ``label`` (a table without a
    protocol column: as it is)."""
    if table is None or "protocol" not in table:
        return [finding(table, *args)]
    said = []
    for name, rows in table.groupby("protocol", sort=False):
        sentence = finding(rows.drop(columns="protocol"), *args)
        said.append(f"{_name(name).capitalize()}{label}: {sentence}" if sentence else None)
    return said


def of_target(table: pd.DataFrame | None, target: str) -> pd.DataFrame | None:
    """The rows of one day target (``map_day`` | ``control_day``) of a matching table; a table
    without a target column is all ``map_day``."""
    if table is None or "target" not in table:
        return table if target == "map_day" else None
    rows = table[table["target"] == target].drop(columns="target")
    return rows if len(rows) else None


def pairing_finding(pairing_metrics: Mapping | None) -> str | None:
    if not pairing_metrics:
        return None
    truth = pairing_metrics.get("truth")
    status = pairing_metrics.get("status", {})
    night = pairing_metrics.get("night_frames", sum(status.values()))
    if truth:
        ours, gps = truth["pipeline"], truth["gps_baseline"]
        return (
            f"Pairing finds the true day frame for {100 * ours['share']:.0f} % of the "
            f"{ours.get('evaluated', night)} night frames (GPS alone: {100 * gps['share']:.0f} %)."
        )
    return f"Pairing verified {status.get('verified', 0)} of {night} night frames (no truth to score it)."


def detector_finding(segmentation_metrics: Mapping | None, cls: str = "traffic_sign") -> str | None:
    """The night AP50 of ``cls`` (boxes) of every model that reports it."""
    if not segmentation_metrics:
        return None
    said = []
    for name, m in sorted((segmentation_metrics.get("models") or {}).items()):
        per_class = m.get("per_condition", {}).get("night", {}).get("bbox", {}).get("per_class", {})
        if cls in per_class:
            said.append(f"{name} {rounded(per_class[cls]['map_50'])}")
    if not said:
        return None
    models = segmentation_metrics["models"].values()
    frames = {m.get("per_condition", {}).get("night", {}).get("frames") for m in models}
    return (
        f"The detector's night {cls.replace('_', ' ')} AP50 (boxes, {'/'.join(str(f) for f in frames)} "
        f"night test frames): {', '.join(said)}."
    )


def matching_finding(table: pd.DataFrame | None, unit: str, units: str) -> str | None:
    """Which conversion has the most verified matches per test ``unit`` (patch, frame), by how
    much over the next method and over the night input."""
    if table is None or not len(table) or "aligned_matches" not in table:
        return None
    ranked = table.sort_values("aligned_matches", ascending=False).reset_index(drop=True)
    best = ranked.iloc[0]
    night = table.loc[table["method"] == NIGHT_INPUT, "aligned_matches"]
    lo, hi = best.get("aligned_matches_ci_low"), best.get("aligned_matches_ci_high")
    known = all(v is not None and not (isinstance(v, float) and math.isnan(v)) for v in (lo, hi))
    interval = f" [{rounded(lo)}, {rounded(hi)}]" if known and lo != hi else ""
    n = int(best[units] if units in best else best["frames"])
    said = (
        f"On verified matches per test {unit} ({n} {units}), {_name(best['method'])} wins with "
        f"{rounded(best['aligned_matches'])}{interval}"
    )
    if len(ranked) > 1:
        said += f", ahead of {_name(ranked.iloc[1]['method'])} ({rounded(ranked.iloc[1]['aligned_matches'])})"
    if len(night) and NIGHT_INPUT not in set(ranked["method"].iloc[:2]):
        said += f"; the night input has {rounded(night.iloc[0])}"
    return said + "."


def _name(method: str) -> str:
    return method.replace("_", " ")


def map_finding(map_localization: pd.DataFrame | None, threshold: str = "within_0.5m_5deg") -> str | None:
    """The best night input of the map localizer (global retrieval), per night traversal."""
    if map_localization is None or threshold not in map_localization:
        return None
    rows = map_localization[
        (map_localization["retrieval"] == "global") & map_localization["traversal"].str.contains("night")
    ]
    if not len(rows):
        return None
    said = []
    for trav, group in rows.groupby("traversal"):
        best = group.sort_values(threshold, ascending=False).iloc[0]
        same = group["features"] == best["features"] if "features" in group else True  # one map's rows
        as_is = group.loc[same & (group["input"] == "night as is"), threshold]
        on = f" ({best['features']})" if "features" in group else ""
        said.append(
            f"{trav}: {best['input']}{on} {rounded(best[threshold])}"
            + (f" (as is {rounded(as_is.iloc[0])})" if len(as_is) else "")
        )
    limit = threshold.removeprefix("within_").replace("m_", " m, ").replace("deg", "°")
    return f"Localized on the day map within ({limit}), the best night input: {'; '.join(said)}."


def regressor_finding(night_localization: pd.DataFrame | None) -> str | None:
    """The pose regressor's best night input (the day control row left aside) and the day's."""
    if night_localization is None or "median_translation_m" not in night_localization:
        return None
    night = night_localization[night_localization["input"].str.startswith("night")]
    if not len(night):
        return None
    best = night.sort_values("median_translation_m").iloc[0]
    day = night_localization.loc[night_localization["input"].str.startswith("day"), "median_translation_m"]
    return (
        f"The pose regressor's best night input is {best['input']}, at a median "
        f"{rounded(best['median_translation_m'])} m"
        + (f" (day, same places: {rounded(day.iloc[0])} m)." if len(day) else ".")
    )
