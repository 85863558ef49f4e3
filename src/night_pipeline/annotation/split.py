"""Train / validation / test split by place along the route, stratified by condition.

Frames are placed along the route by their pose (``x``, ``y`` in local metres) or, without poses, by
GPS (converted to local metres); a dataset with neither is cut into blocks of consecutive frames.
Places are stretches of ``place_length_m`` along a reference trajectory, so every traversal's frames
of one stretch share a ``place_id`` and always land in the same split.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.geometry import geodetic_to_enu

SPLITS = ("train", "val", "test")
METHODS = ("auto", "pose", "gps", "blocks")


def _has(frame: pd.DataFrame, cols: list[str]) -> bool:
    return all(c in frame for c in cols) and bool(frame[cols].notna().all(axis=1).all())


def _positions(frames: pd.DataFrame, method: str) -> tuple[np.ndarray | None, str]:
    if method not in METHODS:
        raise ValueError(f"annotation split: method must be one of {METHODS}, got {method!r}")
    if method in ("auto", "pose") and _has(frames, ["x", "y"]):
        return frames[["x", "y"]].to_numpy(float), "pose"
    if method == "pose":
        raise ValueError("annotation split: method 'pose' but frame_index has missing x/y")
    gps_ok = _has(frames, ["latitude", "longitude"]) and (
        "gps_valid" not in frames or bool(frames["gps_valid"].fillna(False).astype(bool).all())
    )
    if method in ("auto", "gps") and gps_ok:
        lat, lon = frames["latitude"].to_numpy(float), frames["longitude"].to_numpy(float)
        east, north = geodetic_to_enu(lat, lon, float(lat.mean()), float(lon.mean()))[:2]
        return np.stack([east, north], axis=1), "gps"
    if method == "gps":
        raise ValueError("annotation split: method 'gps' but frame_index has missing or invalid GPS")
    return None, "blocks"


def _along_route(frames: pd.DataFrame, xy: np.ndarray) -> np.ndarray:
    """Arc length (m) of each frame's nearest vertex on the longest traversal's trajectory."""
    key = frames["traversal"].astype(str) + "/" + frames["camera"].astype(str)
    ref_key = key.value_counts().sort_index().idxmax()
    ref_mask = (key == ref_key).to_numpy()
    order = np.argsort(frames.loc[ref_mask, "seq"].to_numpy()) if "seq" in frames else slice(None)
    ref = xy[ref_mask][order]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ref, axis=0), axis=1))])
    out = np.empty(len(xy))
    for start in range(0, len(xy), 2048):
        d = np.linalg.norm(xy[start : start + 2048, None, :] - ref[None, :, :], axis=2)
        out[start : start + 2048] = arc[np.argmin(d, axis=1)]
    return out


def assign_places(
    frames: pd.DataFrame,
    place_length_m: float = 25.0,
    block_frames: int = 25,
    method: str = "auto",
    min_blocks: int = 1,
) -> tuple[pd.Series, str]:
    """``place_id`` per frame (index aligned with ``frames``) and the method used. Without poses or
    GPS, blocks of ``block_frames`` consecutive frames, smaller in a traversal too short for
    ``min_blocks`` of them."""
    xy, used = _positions(frames, method)
    if xy is not None:
        s = _along_route(frames, xy)
        return pd.Series([f"place_{int(v // place_length_m):04d}" for v in s], index=frames.index), used
    seq = frames["seq"] if "seq" in frames else frames.groupby(["traversal", "camera"]).cumcount()
    # a traversal shorter than min_blocks blocks is cut finer, so that each split can get some of it
    length = frames.groupby("traversal")["traversal"].transform("size")
    size = np.minimum(int(block_frames), np.maximum(1, length.to_numpy() // max(1, int(min_blocks))))
    ids = [
        f"{t}/block_{int(q) // int(b):04d}"
        for t, q, b in zip(frames["traversal"], seq, size, strict=True)
    ]
    return pd.Series(ids, index=frames.index), used


PLACE_DEFAULTS: dict[str, Any] = {"place_length_m": 25.0, "block_frames": 25, "method": "auto"}


def split_by_place(
    frames: pd.DataFrame, fractions: dict[str, float], seed: int = 0, **places: Any
) -> tuple[pd.DataFrame, dict]:
    """``frame_id, split, place_id`` for every frame of ``frames`` and a summary; ``places``: how
    frames are grouped into places (the keys of :data:`PLACE_DEFAULTS`).

    Places are visited in a seeded random order and each goes to the split furthest below its target
    share of frames, summed over conditions (so day and night are both split by ``fractions``).
    """
    p = checks.with_defaults(PLACE_DEFAULTS, places, "annotation.split")
    place_length_m, block_frames, method = p["place_length_m"], p["block_frames"], p["method"]
    if not isinstance(fractions, dict) or set(fractions) - set(SPLITS):
        checks.fail("annotation.split.fractions", f"a mapping of {list(SPLITS)} to shares", fractions)
    checks.positive("annotation.split.place_length_m", place_length_m)
    checks.integer("annotation.split.block_frames", block_frames, 1)
    checks.integer("annotation.seed", seed)
    fr = {k: checks.number(f"annotation.split.fractions.{k}", fractions.get(k, 0.0), low=0) for k in SPLITS}
    if sum(fr.values()) <= 0:
        raise ValueError(f"annotation split: fractions must be >= 0 and not all zero, got {fractions}")
    total_fr = sum(fr.values())
    fr = {k: v / total_fr for k, v in fr.items()}
    if frames.empty:
        return pd.DataFrame(columns=["frame_id", "split", "place_id"]), {"method": method, "places": 0}
    places, used = assign_places(frames, place_length_m, block_frames, method,
                                 min_blocks=sum(v > 0 for v in fr.values()))
    conditions = (
        frames["condition"].fillna("").astype(str)
        if "condition" in frames
        else pd.Series("", index=frames.index)
    )
    counts = pd.crosstab(places, conditions)
    totals = counts.sum(axis=0)
    rng = np.random.default_rng(seed)
    order = list(counts.index)
    rng.shuffle(order)
    have = {k: pd.Series(0.0, index=counts.columns) for k in SPLITS}
    chosen = {}
    active = [k for k in SPLITS if fr[k] > 0]
    for place in order:
        deficit = {k: float(((fr[k] * totals - have[k]) / totals.clip(lower=1)).sum()) for k in active}
        split = max(active, key=lambda k: (deficit[k], -SPLITS.index(k)))
        chosen[place] = split
        have[split] += counts.loc[place]
    out = pd.DataFrame(
        {
            "frame_id": frames["frame_id"].astype(str).to_numpy(),
            "split": places.map(chosen).to_numpy(),
            "place_id": places.to_numpy(),
        }
    )
    summary = {
        "method": used,
        "places": int(len(counts)),
        "place_length_m": float(place_length_m),
        "frames": {k: {c: int(have[k][c]) for c in counts.columns} for k in SPLITS},
        "places_per_split": {k: sum(v == k for v in chosen.values()) for k in SPLITS},
    }
    return out, summary
