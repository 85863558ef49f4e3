"""Nodes of the ``ingestion`` pipeline: thin wiring around ``night_pipeline.ingestion``."""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping
from pathlib import Path

import pandas as pd

from night_pipeline.incremental import reads
from night_pipeline.ingestion.config import IngestionConfig, check_cameras
from night_pipeline.ingestion.index import (
    assign_conditions,
    attach_stats,
    build_report,
    check_bad_fraction,
    finalise_index,
    quarantine_summary,
    reject_mixed_formats,
    reject_size_mismatch,
)
from night_pipeline.ingestion.sources import list_cambridge, list_raw_layout
from night_pipeline.ingestion.stream import inspect_frames

log = logging.getLogger(__name__)


def list_frames(raw_traversals: pd.DataFrame, raw_metadata: dict, raw_frames: dict, params: dict) -> dict:
    """List every frame of the dataset chosen by ``ingestion.format``.

    ``raw_layout`` reads ``raw_traversals`` and ``raw_metadata`` and checks them against the
    image files of ``raw_frames`` (under ``ingestion.raw_root``); ``cambridge`` reads
    ``dataset_train.txt`` / ``dataset_test.txt`` under ``ingestion.cambridge_root`` and ignores
    the raw-layout tables. Returns ``{"frames": listing, "rejected": [...], "coercions": [...],
    "splits": {...}}``.
    """
    config = IngestionConfig.from_params(params)
    coercions, splits = [], {}
    if config.format == "cambridge":
        frames, rejected, splits = list_cambridge(config.root)
    else:
        frames, rejected, coercions = list_raw_layout(
            raw_traversals,
            raw_metadata,
            config.root,
            files=raw_frames.keys(),
            allow_outside_root=config.allow_outside_root,
        )
    _declare_frames_beside_the_catalog(config.root, frames.get("path", ()), raw_frames,
                                       listings=config.format == "cambridge")
    return {
        "format": config.format,
        "root": str(config.root),
        "frames": frames,
        "rejected": rejected,
        "coercions": coercions,
        "splits": splits,
    }


def _declare_frames_beside_the_catalog(root: Path, paths: Iterable[str], raw_frames: Mapping,
                                       listings: bool) -> None:
    """The frames ``raw_frames`` (the catalog's image files under raw_root) does not hold — under a
    folder symlinked outside raw_root (``allow_outside_root``), or a Cambridge scene — and the
    scene's listings, declared as read: the incremental runner fingerprints them with this node's
    record, so an edited, added or deleted one re-runs ingestion as a frame under raw_root does."""
    if listings:
        reads.declare_glob(root / "dataset_*.txt")
    reads.declare(*(root / p for p in paths if p not in raw_frames))


def inspect_listed_frames(listing: dict, params: dict) -> dict:
    """Decode, hash and measure every listed frame on ``ingestion.workers`` processes
    (streaming, a progress bar); frames that fail are quarantined with their reason."""
    config = IngestionConfig.from_params(params)
    root = Path(listing["root"])
    frames = listing["frames"]
    results = inspect_frames((root / p for p in frames["path"]), config, total=len(frames))
    inspected, rejected = attach_stats(frames, results)
    return {**listing, "frames": inspected, "rejected": listing["rejected"] + rejected}


def build_frame_index(inspection: dict, raw_cameras: dict, params: dict) -> tuple[pd.DataFrame, dict]:
    """Size and format checks, conditions from luminance where missing, the cameras' check and the report.

    Fails with one message carrying the reasons when more than ``ingestion.max_bad_fraction``
    of the frames were quarantined, and naming ``cameras.json`` when it does not describe the
    accepted frames' cameras (raw layout). Returns ``frame_index`` and ``ingestion_report``.
    """
    config = IngestionConfig.from_params(params)
    frames, size_rejects = reject_size_mismatch(inspection["frames"])
    frames, format_rejects = reject_mixed_formats(frames)
    rejected = inspection["rejected"] + size_rejects + format_rejects
    listed = len(inspection["frames"]) + len(inspection["rejected"])
    check_bad_fraction(listed, rejected, config.max_bad_fraction, root=inspection["root"])
    if rejected:  # the run goes on without them: one line saying so
        log.warning("%s", quarantine_summary(listed, rejected))
    if config.format == "raw_layout":
        check_cameras(raw_cameras, frames, str(config.root / "cameras.json"))
    frames, decisions = assign_conditions(frames, config.night_luminance_threshold)
    index = finalise_index(frames)
    extra = {
        "format": inspection["format"],
        "root": inspection["root"],
        "coercions": inspection.get("coercions", []),
    }
    if inspection.get("splits"):
        extra["splits"] = inspection["splits"]
    return index, build_report(index, rejected, decisions, listed, extra)
