"""Nodes of the ``annotation`` pipeline: thin wiring around ``night_pipeline.annotation``."""

from __future__ import annotations

import glob
from pathlib import Path

import pandas as pd

from night_pipeline import stages
from night_pipeline.annotation.canonical import DEFAULT_MAX_UNMATCHED_FRACTION, build_canonical
from night_pipeline.annotation.classmap import ClassMap
from night_pipeline.annotation.importers import ParsedFile, load_partition, read_coco, read_labels
from night_pipeline.annotation.split import split_by_place
from night_pipeline.annotation.transfer import transfer_labels
from night_pipeline.incremental import reads


def _source_files(params: dict) -> list[tuple[str, Path]]:
    """``(format, path)`` of every user label file in ``params['sources']`` (globs, relative to raw_root)."""
    root = Path(params["raw_root"])
    files = []
    for i, source in enumerate(params.get("sources") or []):
        if not isinstance(source, dict) or "format" not in source or "path" not in source:
            raise ValueError(f"annotation.sources[{i}] needs 'format' and 'path', got {source!r}")
        pattern = Path(source["path"])
        pattern = pattern if pattern.is_absolute() else root / pattern
        reads.declare_glob(pattern)  # the incremental runner re-runs this node when a match changes
        matches = sorted(glob.glob(str(pattern), recursive=True))
        if not matches:
            raise FileNotFoundError(f"annotation.sources[{i}]: no file matches {str(pattern)!r}")
        files.extend((source["format"], Path(m)) for m in matches)
    return files


def import_annotations(raw_annotations: dict, frame_index: pd.DataFrame, params: dict) -> tuple[dict, dict]:
    """Read COCO from ``raw_annotations`` (when ``use_raw_annotations``) and the files in ``sources``.

    Returns the canonical COCO set (images linked to ``frame_index`` frame ids) and the import report.
    """
    parsed: list[ParsedFile] = []
    if params.get("use_raw_annotations", True):
        for partition in sorted(raw_annotations):
            path = Path(params["raw_root"]) / partition / "instances_coco.json"
            parsed.append(read_coco(path, load_partition(raw_annotations[partition], path)))
    parsed.extend(read_labels(fmt, path) for fmt, path in _source_files(params))
    # no label file at all is a drive without labels (stage_plan leaves out what needs them)
    class_map = ClassMap.from_params(params["class_map"])
    return build_canonical(parsed, frame_index, class_map, int(params.get("min_area_px", 1)),
                           params.get("max_unmatched_fraction", DEFAULT_MAX_UNMATCHED_FRACTION))


def split_frames(frame_index: pd.DataFrame, params: dict) -> tuple[pd.DataFrame, dict]:
    """Train/val/test split of every frame in ``frame_index`` by place along the route."""
    split = params["split"]
    return split_by_place(
        frame_index,
        split["fractions"],
        int(params.get("seed", 0)),
        place_length_m=float(split.get("place_length_m", 25.0)),
        block_frames=int(split.get("block_frames", 25)),
        method=split.get("method", "auto"),
    )


def transfer_day_labels(annotations: dict, frame_pairs: pd.DataFrame, params: dict) -> tuple[dict, dict]:
    """Day labels of the static classes carried to paired night frames, with agreement on the night labels."""
    cfg = params.get("label_transfer") or {}
    classes = cfg.get("classes") or [
        c["name"] for c in annotations["categories"] if c.get("supercategory") == "static"
    ]
    return transfer_labels(
        annotations,
        frame_pairs,
        classes,
        list(cfg.get("statuses", ["verified"])),
        min_area_px=int(cfg.get("min_area_px", 4)),
        iou_threshold=float(cfg.get("iou_threshold", 0.5)),
    )


def plan_stages(
    frame_index: pd.DataFrame, annotations: dict, data_split: pd.DataFrame, map_traversal: str,
    segmentation_models: dict, protocols: dict, map_sfm: dict | None = None,
) -> dict:
    """``stage_plan.json``: which label- and pose-dependent stages and which evaluation protocols
    this drive can feed, and why not; ``map_sfm`` (``mapping.sfm``): with ``enabled``, a map
    traversal without poses gets a map from its images instead of none."""
    return stages.plan_stages(frame_index, annotations, data_split, map_traversal=map_traversal,
                              segmentation_models=segmentation_models, protocols=protocols,
                              map_from_images=bool((map_sfm or {}).get("enabled", False)))


def report_annotations(import_report: dict, split_summary: dict, transfer_report: dict) -> dict:
    """``annotation_report.json``: import counts, split sizes and label-transfer agreement."""
    return {"import": import_report, "split": split_summary, "label_transfer": transfer_report}
