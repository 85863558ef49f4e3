"""Pairing every night frame with the frame of the reference day traversal at the same place.

For one night frame:

1. candidates: the day frames whose GPS fix lies within ``radius_m`` (KD-tree on fixes
   projected to metres) and whose compass heading agrees; without a valid fix (or when the
   day traversal has none), the ``retrieval_k`` day frames most similar by the global
   descriptor over the whole traversal (image retrieval);
2. ranking: candidates ordered by global-descriptor similarity (HOG of the CLAHE-normalised
   frame, :mod:`night_pipeline.pairing.retrieval`); on the synthetic drive this tells
   neighbours one metre apart apart far better than local features do at night;
3. verification: the best-ranked candidate is matched with ORB on the CLAHE frames and the ratio
   test (or with the feature configuration ``verify.features`` names, as the maps are: ALIKED +
   LightGlue verifies real night frames ORB cannot, :mod:`night_pipeline.pairing.verify`), and a
   RANSAC homography is fitted (day -> night); with at least ``min_inliers`` inliers it is kept (``verified``)
   with its homography. Otherwise its ``neighbour_frames`` sequence neighbours in the day
   traversal (about a metre apart, so within the accuracy tolerance) are verified and the one
   with most inliers is kept. When none verifies, the best-ranked candidate is kept as
   ``unverified`` (homography NaN); with no candidate at all the night frame is ``unpaired``.

   Measured on the default drive (GPS sigma 3 m): ranking by the global descriptor picks a
   day frame within 2 m of the true nearest for 99% of the night frames, while choosing among
   ORB-verified candidates by inliers, by the median inlier flow or by the homography's
   distance from identity reaches only 44-48%: at night ORB finds 10-20 inliers on any frame
   of the same street, so it verifies the place but cannot tell frames a metre apart.

Day-frame features are cached in a bounded LRU cache (candidates of consecutive night
frames overlap), so memory does not grow with the number of frames beyond the global
descriptors (one small vector per day frame).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from night_pipeline import checks
from night_pipeline.pairing.candidates import GpsIndex, fixes_to_metres
from night_pipeline.pairing.features import Features
from night_pipeline.pairing.retrieval import global_descriptor, top_k
from night_pipeline.pairing.verify import (
    NO_HOMOGRAPHY,
    ORB_CLAHE,
    RANSAC_METHODS,
    verification_conf,
    verification_features,
    verify_pair,
)

PAIR_COLUMNS = ["night_frame_id", "day_frame_id", "gps_distance_m", "inliers", "homography", "status"]


@dataclass(frozen=True)
class PairingConfig:
    """Every choice of the pairing, with the defaults of ``conf/base``."""

    radius_m: float = 20.0
    max_candidates: int = 60
    max_heading_diff_deg: float | None = 45.0
    retrieval_k: int = 20
    neighbour_frames: int = 1
    min_inliers: int = 12
    ratio: float = 0.85
    ransac_px: float = 4.0
    ransac_method: str = "usac"
    n_features: int = 1500
    max_side: int = 640
    clahe_clip: float = 3.0
    clahe_tiles: int = 8
    descriptor_size: tuple[int, int] = (128, 96)
    descriptor_cell: int = 8
    cache_size: int = 256
    # the features a verification matches: ORB on the CLAHE frames, or a mapping.features
    # configuration (``verify.features`` in parameters_pairing.yml)
    verify_features: str | dict = ORB_CLAHE

    def __post_init__(self):
        checks.positive("pairing.radius_m", self.radius_m)
        for name in (
            "max_candidates",
            "retrieval_k",
            "min_inliers",
            "n_features",
            "max_side",
            "clahe_tiles",
            "descriptor_cell",
            "cache_size",
        ):
            checks.integer(f"pairing.{name}", getattr(self, name), 1)
        checks.integer("pairing.neighbour_frames", self.neighbour_frames, 0)
        if self.max_heading_diff_deg is not None:
            checks.number("pairing.max_heading_diff_deg", self.max_heading_diff_deg, low=0, high=180)
        checks.number("pairing.ratio", self.ratio, low=0, high=1, open_ends="low")
        checks.positive("pairing.ransac_px", self.ransac_px)
        checks.one_of("pairing.ransac_method", self.ransac_method, RANSAC_METHODS)
        checks.positive("pairing.clahe_clip", self.clahe_clip)
        size = self.descriptor_size
        if not (isinstance(size, tuple) and len(size) == 2):
            checks.fail("pairing.descriptor_size", "[width, height]", size)
        for v in size:
            checks.integer("pairing.descriptor_size", v, self.descriptor_cell)
        verification_conf(self.verify_features)  # an unknown configuration stops here

    @classmethod
    def from_params(cls, params: dict) -> PairingConfig:
        """The pairing's settings from ``params:pairing`` (the keys of other pairing steps,
        ``raw_root``, ``reference_traversal``, ``camera``, ``eval``, are not its business);
        ``verify.features`` is its ``verify_features``."""
        known = set(cls.__dataclass_fields__) - {"verify_features"}
        values = {k: v for k, v in params.items() if k in known}
        features = (params.get("verify") or {}).get("features")
        if features is not None:
            values["verify_features"] = features
        if "descriptor_size" in values:
            size = values["descriptor_size"]
            values["descriptor_size"] = tuple(size) if isinstance(size, list | tuple) else size
        return cls(**values)


@dataclass
class _LRU:
    size: int
    items: OrderedDict = field(default_factory=OrderedDict)

    def get(self, key, make: Callable):
        if key in self.items:
            self.items.move_to_end(key)
            return self.items[key]
        value = make()
        self.items[key] = value
        if len(self.items) > self.size:
            self.items.popitem(last=False)
        return value


def _gps_xy(frames: pd.DataFrame, origin) -> np.ndarray:
    return fixes_to_metres(frames["latitude"].to_numpy(float), frames["longitude"].to_numpy(float), origin)


def gps_origin(day: pd.DataFrame) -> tuple[float, float] | None:
    """Mean fix of the valid day fixes (the projection's origin), or None without any."""
    valid = day[day["gps_valid"]]
    if valid.empty:
        return None
    return float(valid["latitude"].mean()), float(valid["longitude"].mean())


def scale_homography(h: np.ndarray) -> list[float]:
    """Row-major 9 floats of a homography normalised to ``h[2, 2] = 1``."""
    return [float(v) for v in np.asarray(h, float).ravel()]


def _sequence_neighbours(day: pd.DataFrame, window: int) -> dict[int, list[int]]:
    """Row numbers of the frames within ``window`` places of each day frame in its sequence
    (same camera, ordered by ``seq``), nearest first."""
    out: dict[int, list[int]] = {}
    if window <= 0:
        return out
    for _, group in day.groupby("camera", sort=False):
        rows = group.sort_values("seq", kind="stable").index.to_numpy()
        for k, r in enumerate(rows):
            near = [
                rows[k + d] for step in range(1, window + 1) for d in (-step, step) if 0 <= k + d < len(rows)
            ]
            out[int(r)] = [int(v) for v in near]
    return out


def pair_frames(
    night: pd.DataFrame,
    day: pd.DataFrame,
    load: Callable[[str], np.ndarray],
    config: PairingConfig,
    *,
    progress: bool = True,
) -> pd.DataFrame:
    """Pair every night frame (rows of the ``frame_index``) with a day frame.

    ``load(path)`` returns the decoded image of a ``frame_index`` path. Returns the
    ``frame_pairs`` table (columns :data:`PAIR_COLUMNS`), one row per night frame in order.
    """
    day = day.reset_index(drop=True)
    night = night.reset_index(drop=True)
    desc_kw = {"size": config.descriptor_size, "cells": config.descriptor_cell}
    feat_kw = {
        "n_features": config.n_features,
        "max_side": config.max_side,
        "clahe_clip": config.clahe_clip,
        "clahe_tiles": config.clahe_tiles,
    }
    features = verification_conf(config.verify_features)
    day_desc = (
        np.stack(
            [
                global_descriptor(load(p), **desc_kw).astype(np.float16)
                for p in tqdm(day["path"], desc="day descriptors", unit="frame", disable=not progress)
            ]
        )
        if len(day)
        else np.empty((0, 0), np.float16)
    )
    origin = gps_origin(day)
    valid_day = day["gps_valid"].to_numpy(bool)
    day_rows = np.flatnonzero(valid_day)
    index = (
        GpsIndex(_gps_xy(day.iloc[day_rows], origin), day["heading_deg"].to_numpy(float)[day_rows])
        if origin is not None
        else None
    )
    night_xy = _gps_xy(night, origin) if origin is not None else np.full((len(night), 2), np.nan)
    cache = _LRU(int(config.cache_size))
    day_xy = _gps_xy(day, origin) if origin is not None else None
    neighbours = _sequence_neighbours(day, int(config.neighbour_frames))
    rows = []
    for i, frame in enumerate(
        tqdm(
            night.itertuples(index=False),
            total=len(night),
            desc="pairing",
            unit="frame",
            disable=not progress,
        )
    ):
        img = load(frame.path)
        query = global_descriptor(img, **desc_kw)
        if index is not None and bool(frame.gps_valid):
            cand, _ = index.candidates(
                night_xy[i],
                float(frame.heading_deg),
                radius_m=config.radius_m,
                max_candidates=config.max_candidates,
                max_heading_diff_deg=config.max_heading_diff_deg,
            )
            cand = day_rows[cand]
            if cand.size:
                sims = day_desc[cand].astype(np.float32) @ query
                order = np.argsort(-sims, kind="stable")
                cand = cand[order]
        elif len(day):
            cand, _ = top_k(query, day_desc, config.retrieval_k)
        else:
            cand = np.empty(0, int)
        if cand.size == 0:
            rows.append(
                {
                    "night_frame_id": frame.frame_id,
                    "day_frame_id": None,
                    "gps_distance_m": np.nan,
                    "inliers": 0,
                    "homography": list(NO_HOMOGRAPHY),
                    "status": "unpaired",
                }
            )
            continue
        night_feat: Features = verification_features(img, features, **feat_kw)
        j0 = int(cand[0])
        best_j, best = j0, None
        for group in ([j0], neighbours.get(j0, [])):
            for j in group:
                day_feat = cache.get(
                    j, lambda j=j: verification_features(load(day.at[j, "path"]), features, **feat_kw)
                )
                v = verify_pair(
                    night_feat,
                    day_feat,
                    ratio=config.ratio,
                    ransac_px=config.ransac_px,
                    method=config.ransac_method,
                )
                if (
                    v.inliers >= config.min_inliers
                    and v.homography is not None
                    and (best is None or v.inliers > best.inliers)
                ):
                    best_j, best = j, v
            if best is not None:
                break
        gps_dist = (
            float(np.linalg.norm(day_xy[best_j] - night_xy[i]))
            if origin is not None and bool(frame.gps_valid) and valid_day[best_j]
            else np.nan
        )
        rows.append(
            {
                "night_frame_id": frame.frame_id,
                "day_frame_id": str(day.at[best_j, "frame_id"]),
                "gps_distance_m": gps_dist,
                "inliers": int(best.inliers) if best else 0,
                "homography": scale_homography(best.homography) if best else list(NO_HOMOGRAPHY),
                "status": "verified" if best else "unverified",
            }
        )
    return pd.DataFrame(rows, columns=PAIR_COLUMNS).astype({"inliers": "int64", "gps_distance_m": "float64"})


def gps_baseline(night: pd.DataFrame, day: pd.DataFrame) -> pd.DataFrame:
    """The GPS-only baseline: each night frame's nearest day fix, no verification."""
    day = day[day["gps_valid"]].reset_index(drop=True)
    night = night.reset_index(drop=True)
    out = pd.DataFrame(
        {"night_frame_id": night["frame_id"].astype(str), "day_frame_id": None, "gps_distance_m": np.nan}
    )
    origin = gps_origin(day)
    ok = night["gps_valid"].to_numpy(bool)
    if origin is None or not ok.any():
        return out
    idx, dist = GpsIndex(_gps_xy(day, origin)).nearest(_gps_xy(night[ok], origin))
    out.loc[ok, "day_frame_id"] = day["frame_id"].to_numpy()[idx]
    out.loc[ok, "gps_distance_m"] = dist
    return out
