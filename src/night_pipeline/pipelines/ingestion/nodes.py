"""Nodes of the ``ingestion`` pipeline: thin wiring around ``night_pipeline.ingestion``."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from night_pipeline.ingestion.index import (
    assign_conditions,
    attach_stats,
    build_report,
    check_bad_fraction,
    finalise_index,
    reject_size_mismatch,
)
from night_pipeline.ingestion.sources import list_cambridge, list_raw_layout
from night_pipeline.ingestion.stream import inspect_frames

FORMATS = ("raw_layout", "cambridge")


def _root(params: dict) -> Path:
    key = "cambridge_root" if params.get("format", "raw_layout") == "cambridge" else "raw_root"
    if not params.get(key):
        raise ValueError(f"parameter ingestion.{key} is not set")
    return Path(params[key])


def list_frames(raw_traversals: pd.DataFrame, raw_metadata: dict, params: dict) -> dict:
    """List every frame of the dataset chosen by ``ingestion.format``.

    ``raw_layout`` reads ``raw_traversals`` and ``raw_metadata`` (frames under
    ``ingestion.raw_root``); ``cambridge`` reads ``dataset_train.txt`` / ``dataset_test.txt``
    under ``ingestion.cambridge_root`` and ignores the raw-layout tables. Returns
    ``{"frames": listing, "rejected": [...], "splits": {...}}``.
    """
    fmt = params.get("format", "raw_layout")
    if fmt not in FORMATS:
        raise ValueError(f"parameter ingestion.format={fmt!r}: expected one of {FORMATS}")
    if fmt == "cambridge":
        frames, rejected, splits = list_cambridge(_root(params))
    else:
        frames, rejected = list_raw_layout(raw_traversals, raw_metadata, _root(params))
        splits = {}
    return {"format": fmt, "root": str(_root(params)), "frames": frames, "rejected": rejected,
            "splits": splits}


def inspect_listed_frames(listing: dict, params: dict) -> dict:
    """Decode, hash and measure every listed frame on ``ingestion.workers`` processes
    (streaming, a progress bar); frames that fail are quarantined with their reason."""
    root = Path(listing["root"])
    frames = listing["frames"]
    results = inspect_frames((root / p for p in frames["path"]), workers=int(params.get("workers", 1)),
                             chunksize=int(params.get("chunksize", 8)), total=len(frames))
    inspected, rejected = attach_stats(frames, results)
    return {**listing, "frames": inspected, "rejected": listing["rejected"] + rejected}


def build_frame_index(inspection: dict, params: dict) -> tuple[pd.DataFrame, dict]:
    """Size checks, conditions from luminance where missing, and the report.

    Fails with one message when more than ``ingestion.max_bad_fraction`` of the frames were
    quarantined. Returns ``frame_index`` and ``ingestion_report``.
    """
    frames, size_rejects = reject_size_mismatch(inspection["frames"])
    rejected = inspection["rejected"] + size_rejects
    listed = len(inspection["frames"]) + len(inspection["rejected"])
    check_bad_fraction(listed, len(rejected), float(params.get("max_bad_fraction", 0.2)))
    frames, decisions = assign_conditions(frames, float(params.get("night_luminance_threshold", 0.25)))
    index = finalise_index(frames)
    extra = {"format": inspection["format"], "root": inspection["root"]}
    if inspection.get("splits"):
        extra["splits"] = inspection["splits"]
    return index, build_report(index, rejected, decisions, listed, extra)
