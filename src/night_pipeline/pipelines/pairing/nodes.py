"""Nodes of the ``pairing`` pipeline: thin wiring around ``night_pipeline.pairing``."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from night_pipeline.frames import read_frame
from night_pipeline.pairing.metrics import correct_share, summarise
from night_pipeline.pairing.pairing import PairingConfig, gps_baseline, pair_frames


def _reference(frame_index: pd.DataFrame, params: dict) -> str:
    name = params.get("reference_traversal")
    days = frame_index.loc[frame_index["condition"] == "day", "traversal"].drop_duplicates().tolist()
    if name:
        if name not in set(frame_index["traversal"]):
            raise ValueError(f"parameter pairing.reference_traversal={name!r} is not in the frame index "
                             f"(traversals: {sorted(set(frame_index['traversal']))})")
        return name
    if not days:
        raise ValueError("the frame index has no day traversal to pair night frames with")
    return sorted(days)[0] if params.get("reference_order") == "name" else days[0]


def _split(frame_index: pd.DataFrame, params: dict) -> tuple[str, pd.DataFrame, pd.DataFrame]:
    ref = _reference(frame_index, params)
    cam = params.get("camera")
    frames = frame_index if not cam else frame_index[frame_index["camera"] == cam]
    day = frames[frames["traversal"] == ref].sort_values("seq", kind="stable")
    night = frames[frames["condition"] == "night"].sort_values(["traversal", "seq"], kind="stable")
    if night.empty or day.empty:
        counts = frame_index.groupby(["traversal", "condition"]).size().to_dict()
        raise ValueError(f"pairing: no {'night' if night.empty else 'day'} frame to pair"
                         f"{f' from camera {cam!r}' if cam else ''} (frame index: "
                         f"{ {f'{t} ({c})': n for (t, c), n in counts.items()} }); see the ingestion report "
                         f"for quarantined frames")
    return ref, night, day


def pair_night_with_day(frame_index: pd.DataFrame, params: dict) -> pd.DataFrame:
    """Pair every night frame with a frame of the reference day traversal (``frame_pairs``).

    The reference is ``pairing.reference_traversal`` or, when null, the first day traversal;
    frames are read from ``pairing.raw_root``. The homography maps DAY pixels onto NIGHT pixels.
    """
    _, night, day = _split(frame_index, params)
    root = Path(params["raw_root"])
    return pair_frames(night, day, lambda p: read_frame(root / p), PairingConfig.from_params(params))


def pair_night_with_control_day(frame_index: pd.DataFrame, params: dict, control_day: dict) -> pd.DataFrame:
    """Every night frame paired with a frame of ``control_day.traversal`` too: a day drive the map
    was not built from and no converter learned, the evaluation's second day target."""
    from night_pipeline.stages import StageSkipped  # here: the other pairing nodes' fingerprints stay

    control = control_day.get("traversal")
    if not control or control not in set(frame_index["traversal"]):
        raise StageSkipped("control day target", f"control_day.traversal {control!r} is not in this drive")
    if control == _reference(frame_index, params):
        raise ValueError(
            f"control_day.traversal {control!r} is pairing's reference traversal: name another day drive"
        )
    return pair_night_with_day(frame_index, {**params, "reference_traversal": control})


def pair_by_gps_only(frame_index: pd.DataFrame, params: dict) -> pd.DataFrame:
    """The GPS-only baseline: the day frame with the nearest fix, no image verification."""
    _, night, day = _split(frame_index, params)
    return gps_baseline(night, day)


def evaluate_pairs(frame_pairs: pd.DataFrame, baseline_pairs: pd.DataFrame, frame_index: pd.DataFrame,
                   nearest_day_truth: pd.DataFrame | None, params: dict) -> dict:
    """``pairing_metrics``: counts per status, median GPS distance, and where the synthetic
    truth exists, the share within ``pairing.eval.max_distance_m`` / ``max_angle_deg`` of the true
    nearest day frame for the pipeline and the GPS-only baseline."""
    ref, _, day = _split(frame_index, params)
    metrics = {"reference_traversal": ref, **summarise(frame_pairs)}
    ev = params.get("eval", {}) or {}
    kw = {"max_distance_m": float(ev.get("max_distance_m", 2.0)),
          "max_angle_deg": float(ev.get("max_angle_deg", 10.0))}
    if nearest_day_truth is None or len(nearest_day_truth) == 0:
        metrics["truth"] = None
        return metrics
    truth = nearest_day_truth[nearest_day_truth["day_traversal"] == ref]
    truth = truth[truth["night_frame_id"].isin(frame_pairs["night_frame_id"])]
    pipe = correct_share(frame_pairs, truth, day, **kw)
    base = correct_share(baseline_pairs, truth, day, **kw)
    ratio = pipe["share"] / base["share"] if base["share"] else None
    metrics["truth"] = {**kw, "pipeline": pipe, "gps_baseline": base, "ratio_pipeline_to_baseline": ratio}
    return metrics
