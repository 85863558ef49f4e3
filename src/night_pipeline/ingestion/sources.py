"""Listing the frames of a dataset: the raw layout and Cambridge Landmarks.

Both readers return a *listing*: one row per frame to inspect, with the columns of
:data:`LISTING_COLUMNS` (pose and GPS are NaN when the source has none), and the frames they
quarantined already (duplicate ids, metadata rows without a file, files without a row,
malformed rows), each as ``{traversal, frame_id, path, reason, detail}``.

Cambridge Landmarks pose convention: ``dataset_*.txt`` (exported from the VisualSFM NVM
model the dataset ships) writes the camera centre ``X Y Z`` in the model's world frame and the
quaternion ``W P Q R`` (scalar first) of the world-to-camera rotation ``R_cw``; VisualSFM's
camera axes are OpenCV's (x right, y down, z forward). Our contract stores the centre and
``R_wc = R_cw^T``, so the centre is copied and the quaternion is conjugated:
``(qw, qx, qy, qz) = (W, -P, -Q, -R)``. The world frame stays the model's (not ENU, metric
only approximately); there is no GPS.
"""

from __future__ import annotations

import math
import os
import posixpath
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from night_pipeline.ingestion.decode import (
    DUPLICATE_ID,
    IMAGE_SUFFIXES,
    MISSING,
    NO_ROW,
    OUTSIDE,
    UNDECODABLE,
    UNREADABLE,
)

MALFORMED = "malformed_metadata_row"

POSE_COLUMNS = ["x", "y", "z", "qw", "qx", "qy", "qz"]
GPS_COLUMNS = ["latitude", "longitude", "altitude", "heading_deg"]
LISTING_COLUMNS = ["frame_id", "traversal", "condition", "camera", "path", "timestamp",
                   *GPS_COLUMNS, *POSE_COLUMNS]
REQUIRED_TRAVERSAL_COLUMNS = ["traversal"]
REQUIRED_METADATA_COLUMNS = ["frame_id", "file"]
CAMBRIDGE_FILES = {"train": "dataset_train.txt", "test": "dataset_test.txt"}


def _reject(traversal: str, frame_id, path, reason: str, detail: str = "") -> dict:
    return {"traversal": str(traversal), "frame_id": None if frame_id is None else str(frame_id),
            "path": None if path is None else str(path), "reason": reason, "detail": detail}


def _condition(value) -> str | None:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    text = str(value).strip().lower()
    if text in ("", "nan", "none"):
        return None
    if text not in ("day", "night"):
        raise ValueError(f"traversals.csv: condition {value!r} is neither 'day', 'night' nor empty")
    return text


def _numeric(frame: pd.DataFrame, column: str, where: str, coercions: list[dict]) -> np.ndarray:
    """A metadata column as floats; a value that is present but not a number becomes NaN and
    is recorded in ``coercions`` with its row (``where``: the metadata file)."""
    if column not in frame.columns:
        return np.full(len(frame), np.nan)
    values = pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=float)
    present = frame[column].notna().to_numpy() & (frame[column].astype(str).str.strip() != "").to_numpy()
    for i in np.flatnonzero(present & np.isnan(values)):
        coercions.append({"file": where, "row": int(i) + 2, "column": column,
                          "value": str(frame[column].iloc[i]), "action": "not a number: read as missing"})
    return values


def _check_ranges(numbers: dict[str, np.ndarray], where: str, coercions: list[dict]) -> None:
    """Out-of-range latitude/longitude are kept (the frame's GPS is then invalid) and named;
    headings are wrapped into [0, 360) and named."""
    for column, limit in (("latitude", 90.0), ("longitude", 180.0)):
        for i in np.flatnonzero(np.abs(numbers[column]) > limit):
            coercions.append({"file": where, "row": int(i) + 2, "column": column,
                              "value": str(numbers[column][i]),
                              "action": f"outside [-{limit:g}, {limit:g}]: GPS marked invalid"})
    heading = numbers["heading_deg"]
    with np.errstate(invalid="ignore"):
        wrap = np.isfinite(heading) & ((heading < 0) | (heading >= 360))
    for i in np.flatnonzero(wrap):
        coercions.append({"file": where, "row": int(i) + 2, "column": "heading_deg",
                          "value": str(heading[i]), "action": f"wrapped to {heading[i] % 360:g}"})
    numbers["heading_deg"] = np.where(wrap, heading % 360, heading)


def list_image_files(root: str | Path) -> list[str]:
    """Every image file below ``root`` (relative POSIX paths, sorted; hidden files skipped).

    Folder symlinks are not followed (a link to an ancestor would loop); file symlinks are
    listed, and the listing quarantines those that point outside the dataset.
    """
    root = Path(root)
    found = []
    for folder, dirs, names in os.walk(root):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        for name in names:
            path = Path(folder, name)
            if not name.startswith(".") and path.suffix.lower() in IMAGE_SUFFIXES and path.is_file():
                found.append(path.relative_to(root).as_posix())
    return sorted(found)


def _not_listed(path: Path) -> tuple[str, str]:
    """Why a file a metadata row names is not among the dataset's image files."""
    if path.is_file():
        return UNDECODABLE, f"is not an image file (suffix not one of {', '.join(IMAGE_SUFFIXES)})"
    if path.exists():
        return UNREADABLE, "is not a regular file"
    return MISSING, "does not exist"


def inside(root: Path, rel: str) -> bool:
    """Whether ``root / rel`` resolves (symlinks followed, ``..`` applied) inside ``root``, itself
    resolved already; nothing is opened."""
    if Path(rel).is_absolute():
        return False
    return (root / rel).resolve().is_relative_to(root)


def list_raw_layout(traversals: pd.DataFrame, metadata: Mapping[str, pd.DataFrame | Callable],
                    root: Path, files: Iterable[str] | None = None,
                    allow_outside_root: bool = False) -> tuple[pd.DataFrame, list[dict], list[dict]]:
    """List the frames of a dataset in the raw layout (see the README).

    ``traversals`` is ``traversals.csv``; ``metadata`` maps a traversal to its
    ``metadata.csv`` (a DataFrame or a loader, as a PartitionedDataset gives); ``files`` are the
    image files under ``root`` (relative paths; default: :func:`list_image_files`). A row whose
    file resolves outside ``root`` is quarantined as ``outside_dataset`` without being opened,
    unless ``allow_outside_root``. Returns the listing, the quarantined rows and the values
    read otherwise than written (``coercions``: file, row, column, value, action). Raises
    ``ValueError`` naming the file and the column when a required column is missing.
    """
    root = Path(root)
    resolved_root = root.resolve()
    files = set(list_image_files(root) if files is None else files)
    missing = [c for c in REQUIRED_TRAVERSAL_COLUMNS if c not in traversals.columns]
    if missing:
        raise ValueError(f"{root / 'traversals.csv'}: required column(s) {missing} missing")
    conditions = {}
    for row in traversals.to_dict("records"):
        conditions[str(row["traversal"])] = _condition(row.get("condition"))
    absent = [t for t in conditions if t not in metadata]
    if absent:
        raise ValueError(f"traversals.csv names traversal(s) {absent} without a metadata table "
                         f"(expected {root}/<traversal>/metadata.csv)")
    for extra in sorted(set(metadata) - set(conditions)):
        conditions[str(extra)] = None  # a table traversals.csv forgot: classified by luminance
    rows: list[dict] = []
    rejected: list[dict] = []
    coercions: list[dict] = []
    seen: set[str] = set()
    for trav, condition in conditions.items():
        table = metadata[trav]
        table = table() if callable(table) else table
        name = f"{root / trav / 'metadata.csv'}"
        lacking = [c for c in REQUIRED_METADATA_COLUMNS if c not in table.columns]
        if lacking:
            raise ValueError(f"{name}: required column(s) {lacking} missing "
                             f"(has {list(table.columns)})")
        referenced: set[str] = set()
        ts = table["timestamp"] if "timestamp" in table.columns else pd.Series([None] * len(table))
        cams = table["camera"] if "camera" in table.columns else pd.Series(["cam0"] * len(table))
        first = len(coercions)
        numbers = {c: _numeric(table, c, name, coercions) for c in GPS_COLUMNS + POSE_COLUMNS}
        _check_ranges(numbers, name, coercions)
        for note in coercions[first:]:
            note["traversal"] = trav
        for i, (raw_id, raw_file, stamp, cam) in enumerate(zip(table["frame_id"], table["file"], ts, cams,
                                                               strict=True)):
            if pd.isna(raw_id) or pd.isna(raw_file) or "" in (str(raw_id).strip(), str(raw_file).strip()):
                rejected.append(_reject(trav, None if pd.isna(raw_id) else raw_id,
                                        None if pd.isna(raw_file) else raw_file,
                                        MALFORMED, f"{name} row {i + 2}: empty frame_id or file"))
                continue
            fid, rel = str(raw_id), posixpath.normpath(str(raw_file).strip().replace("\\", "/"))
            referenced.add(rel)
            if fid in seen:
                rejected.append(_reject(trav, fid, rel, DUPLICATE_ID,
                                        f"{name} row {i + 2}: frame_id already used"))
                continue
            seen.add(fid)
            if not allow_outside_root and not inside(resolved_root, rel):
                rejected.append(_reject(trav, fid, rel, OUTSIDE,
                                        f"{name} row {i + 2}: {rel} resolves outside {root} "
                                        f"(ingestion.allow_outside_root is false)"))
                continue
            if rel not in files and not (allow_outside_root and (root / rel).is_file()):
                reason, why = _not_listed(root / rel)
                rejected.append(_reject(trav, fid, rel, reason, f"{name} row {i + 2}: {rel} {why}"))
                continue
            row = {"frame_id": fid, "traversal": trav, "condition": condition,
                   "camera": "cam0" if pd.isna(cam) else str(cam), "path": rel,
                   "timestamp": None if pd.isna(stamp) else str(stamp)}
            row.update({c: float(numbers[c][i]) for c in numbers})
            rows.append(row)
        for rel in sorted(f for f in files if f.startswith(f"{trav}/")):
            if rel not in referenced:
                rejected.append(_reject(trav, Path(rel).stem, rel, NO_ROW, f"not listed in {name}"))
    return pd.DataFrame(rows, columns=LISTING_COLUMNS), rejected, coercions


def cambridge_to_contract(position, wpqr) -> tuple[np.ndarray, np.ndarray]:
    """Camera centre and ``R_wc`` quaternion ``(qw, qx, qy, qz)`` from a Cambridge pose."""
    q = np.asarray(wpqr, dtype=float)
    q = q / np.linalg.norm(q)
    q = np.array([q[0], -q[1], -q[2], -q[3]])
    q = (q if q[0] >= 0 else -q) + 0.0  # no negative zeros
    return np.asarray(position, dtype=float), q


def list_cambridge(root: Path) -> tuple[pd.DataFrame, list[dict], dict[str, str]]:
    """List a Cambridge Landmarks scene (``dataset_train.txt`` / ``dataset_test.txt``).

    Traversals are the sequences (``seq1`` ...), condition ``day``, camera ``cam0``, frame id
    ``<seq>_<frame>``; returns the listing, the quarantined rows and the split of every
    traversal (``train`` / ``test``).
    """
    root = Path(root)
    resolved_root = root.resolve()
    files = {split: root / name for split, name in CAMBRIDGE_FILES.items() if (root / name).is_file()}
    if not files:
        raise ValueError(f"{root}: no Cambridge Landmarks listing "
                         f"({' or '.join(CAMBRIDGE_FILES.values())}) found")
    rows, rejected, splits = [], [], {}
    seen: set[str] = set()
    for split, listing in files.items():
        lines = listing.read_text().splitlines()
        for lineno, line in enumerate(lines[3:], start=4):
            parts = line.split()
            if not parts:
                continue
            rel = parts[0].replace("\\", "/")
            trav = rel.split("/")[0] if "/" in rel else "seq0"
            fid = f"{trav}_{Path(rel).stem}"
            try:
                values = [float(v) for v in parts[1:8]]
                if len(values) != 7 or not all(np.isfinite(values)) or np.linalg.norm(values[3:]) == 0:
                    raise ValueError
            except ValueError:
                rejected.append(_reject(trav, fid, rel, MALFORMED,
                                        f"{listing.name} line {lineno}: expected 'file X Y Z W P Q R'"))
                continue
            if fid in seen:
                rejected.append(_reject(trav, fid, rel, DUPLICATE_ID, f"{listing.name} line {lineno}"))
                continue
            seen.add(fid)
            if not inside(resolved_root, rel):
                rejected.append(_reject(trav, fid, rel, OUTSIDE,
                                        f"{listing.name} line {lineno}: resolves outside {root}"))
                continue
            if not (root / rel).exists():
                rejected.append(_reject(trav, fid, rel, MISSING, f"{listing.name} line {lineno}: no file"))
                continue
            splits.setdefault(trav, split)
            centre, q = cambridge_to_contract(values[:3], values[3:])
            rows.append({"frame_id": fid, "traversal": trav, "condition": "day", "camera": "cam0",
                         "path": rel, "timestamp": None,
                         **dict.fromkeys(GPS_COLUMNS, np.nan),
                         **dict(zip(POSE_COLUMNS, [*centre, *q], strict=True))})
    return pd.DataFrame(rows, columns=LISTING_COLUMNS), rejected, splits
