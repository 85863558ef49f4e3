"""Canonical COCO annotation set from parsed label files: class mapping, frame matching, validation."""

from __future__ import annotations

import logging
from collections import Counter
from pathlib import PurePosixPath

import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.annotation.classmap import ClassMap
from night_pipeline.annotation.importers import ParsedFile, RawLabel
from night_pipeline.annotation.masks import clip_polygon, decode_rle, encode_rle, polygons_to_rle

logger = logging.getLogger(__name__)

# a label file of which more images than this fit no frame is refused: it is another drive's or
# names its images in another scheme (a few may be frames that ingestion quarantined)
DEFAULT_MAX_UNMATCHED_FRACTION = 0.5


class UnmatchedLabelsError(ValueError):
    """A label file too many of whose images fit no frame of ``frame_index``."""


class AmbiguousLabelError(ValueError):
    """A label file's image whose name fits more than one frame of ``frame_index``."""


class FrameMatcher:
    """Finds the one ``frame_index`` row of a label file's image key: its frame id, its path, a
    path one ends with (whole components), or its file stem.

    A key that fits several frames (``000003.png`` in a drive whose traversals both have that file)
    is an :class:`AmbiguousLabelError` naming every candidate, never the first one found.
    """

    def __init__(self, frame_index: pd.DataFrame):
        self.rows = {str(r.frame_id): r for r in frame_index.itertuples(index=False)}
        self.by_path = {_norm_path(r.path): str(r.frame_id) for r in frame_index.itertuples(index=False)}
        # paths by file name and by stem, so a key is compared with the frames of its name only
        self.by_name: dict[str, list[str]] = {}
        self.by_stem: dict[str, list[str]] = {}
        for path in self.by_path:
            self.by_name.setdefault(PurePosixPath(path).name, []).append(path)
            self.by_stem.setdefault(PurePosixPath(path).stem, []).append(path)

    def candidates(self, key: str, frame_id: str | None = None) -> list[str]:
        """Frame ids ``key`` fits at the first rule that fits any: none, one, or (ambiguous) several."""
        if frame_id is not None and str(frame_id) in self.rows:
            return [str(frame_id)]
        if key in self.rows:
            return [key]
        path = _norm_path(key)
        if path in self.by_path:
            return [self.by_path[path]]
        # one path ends the other, in whole components
        parts = PurePosixPath(path).parts
        suffixes = [known for known in self.by_name.get(PurePosixPath(path).name, [])
                    if _ends_alike(parts, PurePosixPath(known).parts)]
        if suffixes:
            return sorted(self.by_path[k] for k in suffixes)
        stem = PurePosixPath(path).stem
        if stem in self.rows:
            return [stem]
        return sorted(self.by_path[k] for k in self.by_stem.get(stem, []))

    def match(self, key: str, frame_id: str | None = None, source: str = "") -> str | None:
        """The frame id of ``key`` (``None`` when it fits no frame); ``source`` (the label file)
        is named when it fits several."""
        found = self.candidates(key, frame_id)
        if len(found) > 1:
            frames = ", ".join(f"{fid} ({self.rows[fid].path})" for fid in found)
            raise AmbiguousLabelError(
                f"{source + ': ' if source else ''}image {key!r} fits {len(found)} frames of frame_index: "
                f"{frames}; name the frame by its path under raw_root or give its frame_id"
            )
        return found[0] if found else None


def _ends_alike(a: tuple[str, ...], b: tuple[str, ...]) -> bool:
    n = min(len(a), len(b))
    return a[-n:] == b[-n:]


def _norm_path(path: str) -> str:
    return str(path).replace("\\", "/").lstrip("./")


def _geometry_rle(label: RawLabel, width: int, height: int, counts: Counter, where: str) -> dict | None:
    """RLE of a label at the frame's size; polygons outside the image are clipped and counted."""
    if label.kind == "rle":
        rle = label.geometry
        size = [int(v) for v in rle["size"]]
        if size != [height, width]:
            raise ValueError(f"{where}: RLE size {size} differs from the frame's {[height, width]}")
        return encode_rle(decode_rle(rle))
    if label.kind == "box":
        x, y, w, h = label.geometry
        polys = [[x, y, x + w, y, x + w, y + h, x, y + h]]
    else:
        polys = label.geometry
    clipped_any, out = False, []
    for poly in polys:
        pts, moved = clip_polygon(np.asarray(poly, float).reshape(-1, 2), width, height)
        clipped_any |= moved
        out.append(pts.ravel().tolist())
    if clipped_any:
        counts["polygons_clipped"] += 1
    return polygons_to_rle(out, width, height)


def _check_unmatched_share(pf: ParsedFile, unmatched_keys: list[str], max_fraction: float) -> None:
    """Raise :class:`UnmatchedLabelsError` naming the file when more than ``max_fraction`` of its
    images fit no frame (labels of another drive, or file names in another scheme)."""
    if not pf.images or len(unmatched_keys) / len(pf.images) <= max_fraction:
        return
    raise UnmatchedLabelsError(
        f"{pf.path}: {len(unmatched_keys)} of its {len(pf.images)} images fit no frame of frame_index, "
        f"more than annotation.max_unmatched_fraction={max_fraction}; e.g. {unmatched_keys[:5]} "
        "(are the labels of this drive? frames quarantined by ingestion fit none: see ingestion_report.json)"
    )


def build_canonical(
    parsed: list[ParsedFile], frame_index: pd.DataFrame, class_map: ClassMap, min_area_px: int = 1,
    max_unmatched_fraction: float = DEFAULT_MAX_UNMATCHED_FRACTION,
) -> tuple[dict, dict]:
    """One COCO dict for all files (images carry ``frame_id``, annotations ``object_id``) and a report.

    Raises ``UnknownClassError`` naming the file for a class that is neither mapped nor ignored,
    ``AmbiguousLabelError`` for an image that fits several frames, ``UnmatchedLabelsError`` for a
    file more than ``max_unmatched_fraction`` of whose images fit no frame, and ``ValueError`` for a
    frame size that disagrees with ``frame_index``. Everything dropped is counted, and images that
    fit no frame are logged.
    """
    checks.integer("annotation.min_area_px", min_area_px, 1)
    checks.number("annotation.max_unmatched_fraction", max_unmatched_fraction, low=0, high=1)
    matcher = FrameMatcher(frame_index)
    counts: Counter = Counter()
    per_class: Counter = Counter()
    ignored: Counter = Counter()
    skipped: Counter = Counter()
    unmatched: dict[tuple[str, str], dict] = {}  # (file, image key) -> entry
    duplicates: list[dict] = []
    images: dict[str, dict] = {}
    anns: list[dict] = []
    object_ids_seen: dict[tuple[str, str], str] = {}
    for pf in parsed:
        counts["files"] += 1
        skipped.update(pf.skipped)
        for dup in pf.duplicate_ids:
            duplicates.append({"file": pf.path, "kind": "annotation id", "id": dup})
        keys = {}
        for im in pf.images:
            fid = matcher.match(im.key, im.frame_id, source=pf.path)
            keys[im.key] = fid
            if fid is None:
                unmatched.setdefault((pf.path, im.key), {"file": pf.path, "image": im.key, "annotations": 0})
                continue
            row = matcher.rows[fid]
            for dim, given in (("width", im.width), ("height", im.height)):
                if given is not None and int(given) != int(getattr(row, dim)):
                    raise ValueError(
                        f"{pf.path}: image {im.key!r} has {dim} {given}, but frame {fid!r} in "
                        f"frame_index has {int(getattr(row, dim))}"
                    )
            if fid not in images:
                images[fid] = {
                    "id": len(images) + 1,
                    "frame_id": fid,
                    "file_name": str(row.path),
                    "width": int(row.width),
                    "height": int(row.height),
                }
        _check_unmatched_share(pf, [k for k, fid in keys.items() if fid is None], max_unmatched_fraction)
        for label in pf.labels:
            where = f"{pf.path} (annotation {label.source_id}, image {label.image_key!r})"
            canonical = class_map.resolve(label.class_name, where=where)
            if canonical is None:
                ignored[str(label.class_name)] += 1
                continue
            fid = keys.get(label.image_key)
            if fid is None:
                entry = unmatched.setdefault(
                    (pf.path, label.image_key), {"file": pf.path, "image": label.image_key, "annotations": 0}
                )
                entry["annotations"] += 1
                continue
            image = images[fid]
            rle = _geometry_rle(label, image["width"], image["height"], counts, where)
            mask = decode_rle(rle)
            area = int(mask.sum())
            if area < max(min_area_px, 1):
                counts["dropped_empty_or_small"] += 1
                continue
            ys, xs = np.nonzero(mask)
            object_id = str(label.object_id) if label.object_id else f"{canonical}_{fid}_{len(anns) + 1:05d}"
            if (fid, object_id) in object_ids_seen:
                duplicates.append(
                    {
                        "file": pf.path,
                        "kind": "object_id in one frame",
                        "id": object_id,
                        "frame_id": fid,
                        "first_in": object_ids_seen[(fid, object_id)],
                    }
                )
            object_ids_seen[(fid, object_id)] = pf.path
            anns.append(
                {
                    "id": len(anns) + 1,
                    "image_id": image["id"],
                    "category_id": class_map.label(canonical),
                    "segmentation": rle,
                    "area": area,
                    "bbox": [
                        int(xs.min()),
                        int(ys.min()),
                        int(xs.max() - xs.min() + 1),
                        int(ys.max() - ys.min() + 1),
                    ],
                    "iscrowd": 0,
                    "object_id": object_id,
                    "source_format": label.kind,
                    "attributes": label.attributes,
                }
            )
            per_class[canonical] += 1
    if unmatched:
        examples = ", ".join(f"{v['image']!r} ({v['file']})" for v in list(unmatched.values())[:5])
        logger.warning("annotation: %d label image(s) fit no frame of frame_index (%d annotation(s) "
                       "dropped), e.g. %s", len(unmatched), sum(v["annotations"] for v in unmatched.values()),
                       examples)
    coco = {
        "info": {"description": "night_pipeline canonical annotations", "version": "1.0"},
        "images": sorted(images.values(), key=lambda r: r["id"]),
        "annotations": anns,
        "categories": class_map.categories(),
    }
    report = {
        "files": counts["files"],
        "images": len(images),
        "annotations": len(anns),
        "per_class": dict(sorted(per_class.items())),
        "ignored_per_class": dict(sorted(ignored.items())),
        "polygons_clipped": counts["polygons_clipped"],
        "dropped_empty_or_small": counts["dropped_empty_or_small"],
        "skipped_shapes": dict(sorted(skipped.items())),
        "unmatched_images": len(unmatched),
        "unmatched_annotations": int(sum(v["annotations"] for v in unmatched.values())),
        "unmatched": sorted(unmatched.values(), key=lambda v: (v["file"], v["image"]))[:200],
        "duplicates": len(duplicates),
        "duplicate_details": duplicates[:200],
        "frames_without_labels": int(len(frame_index) - len(images)),
    }
    return coco, report
