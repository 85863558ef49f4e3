"""From a listing and the decoded statistics to the ``frame_index`` and its report."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pandas as pd

from night_pipeline.ingestion.condition import classify_condition
from night_pipeline.ingestion.decode import MIXED_FORMAT, SIZE_MISMATCH, FrameStats
from night_pipeline.ingestion.sources import GPS_COLUMNS, POSE_COLUMNS

STAT_COLUMNS = ["width", "height", "channels", "bit_depth", "mean_luminance", "sharpness", "content_hash"]
FRAME_INDEX_COLUMNS = [
    "frame_id",
    "traversal",
    "condition",
    "condition_source",
    "camera",
    "path",
    *STAT_COLUMNS,
    "timestamp",
    *GPS_COLUMNS,
    *POSE_COLUMNS,
    "gps_valid",
    "seq",
]


class TooManyBadFrames(ValueError):
    """More frames were quarantined than the configured fraction allows."""


def attach_stats(listing: pd.DataFrame, results) -> tuple[pd.DataFrame, list[dict]]:
    """Join per-frame inspection results (in listing order) to the listing.

    ``results`` yields ``(FrameStats | None, reason, detail)``; failed frames become rejects.
    """
    stats: list[dict] = []
    keep: list[int] = []
    rejected: list[dict] = []
    records = listing[["traversal", "frame_id", "path"]].to_dict("records")
    n = 0
    for i, (result, reason, detail) in enumerate(results):
        n += 1
        if result is None:
            rejected.append({**records[i], "reason": reason, "detail": detail})
            continue
        assert isinstance(result, FrameStats)
        keep.append(i)
        stats.append({c: getattr(result, c) for c in STAT_COLUMNS})
    if n != len(listing):
        raise RuntimeError(f"got {n} inspection results for {len(listing)} listed frames")
    frames = listing.iloc[keep].reset_index(drop=True)
    stat_frame = pd.DataFrame(stats, columns=STAT_COLUMNS)
    return pd.concat([frames, stat_frame], axis=1), rejected


def reject_size_mismatch(frames: pd.DataFrame) -> tuple[pd.DataFrame, list[dict]]:
    """Quarantine frames whose size differs from the most common size of their camera in
    their traversal (ties: the size of the first frame). Traversals may differ."""
    bad = np.zeros(len(frames), dtype=bool)
    rejected = []
    for (trav, cam), group in frames.groupby(["traversal", "camera"], sort=False):
        sizes = list(zip(group["width"], group["height"], strict=True))
        counts = Counter(sizes)
        best = max(counts.values())
        ref = next(s for s in sizes if counts[s] == best)
        for idx, size in zip(group.index, sizes, strict=True):
            if size != ref:
                bad[frames.index.get_loc(idx)] = True
                rejected.append(
                    {
                        "traversal": trav,
                        "frame_id": frames.at[idx, "frame_id"],
                        "path": frames.at[idx, "path"],
                        "reason": SIZE_MISMATCH,
                        "detail": f"{size[0]}x{size[1]}, camera {cam} of traversal {trav} "
                        f"is {ref[0]}x{ref[1]}",
                    }
                )
    return frames.loc[~bad].reset_index(drop=True), rejected


def pixel_format(channels: int, bit_depth: int) -> str:
    kind = {1: "gray", 3: "RGB", 4: "RGBA"}.get(int(channels), f"{int(channels)} channels")
    return f"{kind} {int(bit_depth)}-bit"


def reject_mixed_formats(frames: pd.DataFrame) -> tuple[pd.DataFrame, list[dict]]:
    """Quarantine frames whose channels or bit depth differ from the dataset's most common ones
    (ties: the first frame's). Every stage after ingestion takes one format for all frames (the
    masking study's channel statistics, the pose regressor's input, the translators' tensors), so
    an RGBA, gray or 16-bit frame among 8-bit colour ones is refused here, naming it."""
    formats = list(zip(frames["channels"], frames["bit_depth"], strict=True))
    if not formats:
        return frames, []
    counts = Counter(formats)
    best = max(counts.values())
    ref = next(f for f in formats if counts[f] == best)
    bad = np.array([f != ref for f in formats], dtype=bool)
    rejected = [
        {
            "traversal": frames.at[i, "traversal"],
            "frame_id": frames.at[i, "frame_id"],
            "path": frames.at[i, "path"],
            "reason": MIXED_FORMAT,
            "detail": f"{pixel_format(*formats[k])} where {best} of the {len(formats)} frames are "
            f"{pixel_format(*ref)} (one format for the whole dataset)",
        }
        for k, i in enumerate(frames.index)
        if bad[k]
    ]
    return frames.loc[~bad].reset_index(drop=True), rejected


def assign_conditions(frames: pd.DataFrame, threshold: float) -> tuple[pd.DataFrame, dict]:
    """Fill the condition of traversals that lack one from luminance; returns the decisions."""
    frames = frames.copy()
    frames["condition_source"] = "given"
    decisions = {}
    for trav, group in frames.groupby("traversal", sort=False):
        given = group["condition"].dropna().unique()
        if len(given):
            decisions[trav] = {
                "condition": str(given[0]),
                "source": "given",
                "median_luminance": float(group["mean_luminance"].median()),
            }
            continue
        condition, median = classify_condition(group["mean_luminance"], threshold)
        frames.loc[group.index, "condition"] = condition
        frames.loc[group.index, "condition_source"] = "luminance"
        decisions[trav] = {
            "condition": condition,
            "source": "luminance",
            "median_luminance": median,
            "threshold": float(threshold),
        }
    return frames, decisions


def gps_valid(frames: pd.DataFrame) -> np.ndarray:
    """True where latitude and longitude are finite and in range."""
    lat = frames["latitude"].to_numpy(dtype=float)
    lon = frames["longitude"].to_numpy(dtype=float)
    with np.errstate(invalid="ignore"):
        return np.isfinite(lat) & np.isfinite(lon) & (np.abs(lat) <= 90) & (np.abs(lon) <= 180)


def finalise_index(frames: pd.DataFrame) -> pd.DataFrame:
    """Typed ``frame_index`` with ``gps_valid`` and ``seq`` (order by timestamp, then listing,
    within traversal and camera)."""
    frames = frames.reset_index(drop=True).copy()
    frames["gps_valid"] = gps_valid(frames)
    stamp = pd.to_datetime(frames["timestamp"], errors="coerce", format="ISO8601")
    order = pd.DataFrame(
        {"t": stamp, "i": np.arange(len(frames)), "trav": frames["traversal"], "cam": frames["camera"]}
    )
    order = order.sort_values(["t", "i"], na_position="last", kind="stable")
    seq = order.groupby(["trav", "cam"], sort=False).cumcount()
    frames["seq"] = seq.reindex(frames.index).astype("int64")
    for c in ("width", "height", "channels", "bit_depth"):
        frames[c] = frames[c].astype("int64")
    for c in ("mean_luminance", "sharpness", *GPS_COLUMNS, *POSE_COLUMNS):
        frames[c] = frames[c].astype("float64")
    for c in ("frame_id", "traversal", "condition", "condition_source", "camera", "path", "content_hash"):
        frames[c] = frames[c].astype(str)
    frames["timestamp"] = frames["timestamp"].astype(object).where(frames["timestamp"].notna(), None)
    frames = frames.sort_values(["traversal", "camera", "seq"], kind="stable").reset_index(drop=True)
    return frames[FRAME_INDEX_COLUMNS]


def check_bad_fraction(listed: int, rejected: list[dict], max_fraction: float, root: str = "") -> None:
    """Raise :class:`TooManyBadFrames` when ``len(rejected) / listed`` exceeds ``max_fraction``
    or no frame is left. The message carries the reasons (counts and examples), because a
    failed node saves no report."""
    fraction = len(rejected) / listed if listed else 1.0
    if fraction <= float(max_fraction) and len(rejected) < listed:
        return
    reasons = Counter(r["reason"] for r in rejected)
    lines = [f"  {reason}: {count}" for reason, count in sorted(reasons.items(), key=lambda kv: -kv[1])]
    examples = [f"  {r['path']}: {r['reason']} ({r['detail']})" for r in rejected[:10]]
    where = f" under {root}" if root else ""
    if listed == 0:
        head = f"ingestion found no frame to ingest{where}"
    elif len(rejected) >= listed:
        head = f"ingestion: all {listed} listed frames{where} were quarantined, none is left"
    else:
        head = (
            f"ingestion: {len(rejected)} of {listed} frames{where} ({fraction:.1%}) were quarantined, "
            f"more than ingestion.max_bad_fraction={max_fraction}"
        )
    body = "\n".join(["reasons:", *lines, "first quarantined frames:", *examples]) if rejected else ""
    raise TooManyBadFrames(f"{head}\n{body}".rstrip())


def quarantine_summary(listed: int, rejected: list[dict], shown: int = 5) -> str:
    """One line on the frames a run goes on without: how many, why, and the first ones named."""
    reasons = ", ".join(f"{r}: {n}" for r, n in sorted(Counter(r["reason"] for r in rejected).items()))
    first = "; ".join(f"{r['path']} ({r['reason']}: {r['detail']})" for r in rejected[:shown])
    more = f"; and {len(rejected) - shown} more" if len(rejected) > shown else ""
    return (
        f"ingestion: {len(rejected)} of {listed} frames quarantined ({reasons}), each listed in "
        f"ingestion_report.json: {first}{more}"
    )


def build_report(
    frames: pd.DataFrame, rejected: list[dict], decisions: dict, listed: int, extra: dict | None = None
) -> dict:
    """Counts per traversal, the condition decisions and every quarantined frame."""
    per = {}
    rej_by_trav = Counter(r["traversal"] for r in rejected)
    for trav in sorted(set(frames["traversal"]) | set(rej_by_trav)):
        group = frames[frames["traversal"] == trav]
        reasons = Counter(r["reason"] for r in rejected if r["traversal"] == trav)
        per[trav] = {
            "accepted": len(group),
            "rejected": int(rej_by_trav.get(trav, 0)),
            "reasons": dict(sorted(reasons.items())),
            "cameras": sorted(group["camera"].unique().tolist()),
            "sizes": sorted({f"{w}x{h}" for w, h in zip(group["width"], group["height"], strict=True)}),
            "gps_invalid": int((~group["gps_valid"]).sum()) if len(group) else 0,
            "coerced_values": sum(1 for c in (extra or {}).get("coercions", []) if c["traversal"] == trav),
            **(
                {
                    "condition": decisions[trav]["condition"],
                    "condition_source": decisions[trav]["source"],
                    "median_luminance": decisions[trav]["median_luminance"],
                }
                if trav in decisions
                else {}
            ),
        }
    return {
        "listed": int(listed),
        "accepted": len(frames),
        "rejected": len(rejected),
        "bad_fraction": (len(rejected) / listed) if listed else 0.0,
        "reasons": dict(sorted(Counter(r["reason"] for r in rejected).items())),
        # the one format of every accepted frame (reject_mixed_formats)
        "pixel_format": pixel_format(frames["channels"].iloc[0], frames["bit_depth"].iloc[0])
        if len(frames)
        else None,
        "traversals": per,
        "conditions": decisions,
        "rejected_frames": rejected,
        **(extra or {}),
    }
