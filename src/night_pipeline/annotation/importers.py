"""Readers for labelling-tool exports: COCO instances JSON, LabelMe JSON, CVAT for images XML.

Every reader turns one file into ``RawImage`` and ``RawLabel`` records (tool-neutral, class names not
yet mapped); ``IMPORTERS`` is the registry that parameters name. Malformed files raise
``AnnotationFormatError`` naming the file and the position (line/column, or the entry).
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from night_pipeline.annotation.masks import encode_rle


class AnnotationFormatError(ValueError):
    """A label file that cannot be parsed or lacks a required field."""


@dataclass
class RawImage:
    key: str  # file name / path as the tool wrote it
    width: int | None
    height: int | None
    frame_id: str | None = None


@dataclass
class RawLabel:
    image_key: str
    class_name: str
    kind: str  # rle | polygon | box
    geometry: Any  # RLE dict | list of flat polygons | [x, y, w, h]
    source_id: str  # id inside the file (for duplicate checks)
    object_id: str | None = None
    attributes: dict = field(default_factory=dict)


@dataclass
class ParsedFile:
    path: str
    images: list[RawImage] = field(default_factory=list)
    labels: list[RawLabel] = field(default_factory=list)
    skipped: dict[str, int] = field(default_factory=dict)  # reason -> count
    duplicate_ids: list[str] = field(default_factory=list)


def _load_json(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise AnnotationFormatError(f"{path}: not UTF-8 text ({exc})") from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise AnnotationFormatError(
            f"{path}: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from exc
    except RecursionError as exc:
        raise AnnotationFormatError(f"{path}: JSON nested too deeply to parse; not a label file") from exc


def load_partition(loader, path: Path) -> Any:
    """The content of a lazily loaded label file (a partitioned dataset's loader), with any
    failure to parse it named by its path."""
    if not callable(loader):
        return loader
    try:
        return loader()
    except RecursionError as exc:
        raise AnnotationFormatError(f"{path}: JSON nested too deeply to parse; not a label file") from exc
    except Exception as exc:  # noqa: BLE001  (the dataset's own error, with the file named)
        raise AnnotationFormatError(f"{path}: could not be read ({type(exc).__name__}: {exc})") from exc


def _need(entry: dict, key: str, path: Path, where: str):
    if not isinstance(entry, dict) or key not in entry:
        raise AnnotationFormatError(f"{path}: {where} has no {key!r}")
    return entry[key]


def read_coco(path: Path, data: dict | None = None) -> ParsedFile:
    """COCO instances JSON: polygons, compressed or uncompressed RLE, or box-only annotations."""
    data = _load_json(path) if data is None else data
    if not isinstance(data, dict):
        raise AnnotationFormatError(f"{path}: COCO file must hold an object, got {type(data).__name__}")
    for key in ("images", "annotations", "categories"):
        if not isinstance(data.get(key), list):
            raise AnnotationFormatError(f"{path}: COCO file has no list {key!r}")
    out = ParsedFile(str(path))
    cats = {}
    for i, cat in enumerate(data["categories"]):
        cats[_need(cat, "id", path, f"categories[{i}]")] = str(_need(cat, "name", path, f"categories[{i}]"))
    images = {}
    for i, im in enumerate(data["images"]):
        image_id = _need(im, "id", path, f"images[{i}]")
        if image_id in images:
            raise AnnotationFormatError(
                f"{path}: images[{i}] repeats image id {image_id!r}; its annotations would be ambiguous"
            )
        key = str(im.get("file_name") or im.get("frame_id") or "")
        if not key:
            raise AnnotationFormatError(f"{path}: images[{i}] has neither 'file_name' nor 'frame_id'")
        images[image_id] = RawImage(
            key, _int_or_none(im.get("width")), _int_or_none(im.get("height")), im.get("frame_id")
        )
    out.images = list(images.values())
    seen: set = set()
    for i, ann in enumerate(data["annotations"]):
        where = f"annotations[{i}]"
        ann_id = ann.get("id", f"#{i}") if isinstance(ann, dict) else None
        image_id = _need(ann, "image_id", path, where)
        if image_id not in images:
            raise AnnotationFormatError(
                f"{path}: {where} (id {ann_id}) refers to image_id {image_id!r}, which is not in 'images'"
            )
        cat = _need(ann, "category_id", path, where)
        if cat not in cats:
            raise AnnotationFormatError(
                f"{path}: {where} (id {ann_id}) has category_id {cat!r}, which is not in 'categories'"
            )
        if ann_id in seen:
            out.duplicate_ids.append(str(ann_id))
        seen.add(ann_id)
        seg = ann.get("segmentation")
        if isinstance(seg, dict):
            if "counts" not in seg or "size" not in seg:
                raise AnnotationFormatError(f"{path}: {where} (id {ann_id}) RLE needs 'counts' and 'size'")
            kind, geometry = "rle", seg
        elif isinstance(seg, list) and seg:
            polys = [p for p in seg if isinstance(p, list)]
            if len(polys) != len(seg) or any(len(p) < 6 or len(p) % 2 for p in polys):
                raise AnnotationFormatError(
                    f"{path}: {where} (id {ann_id}) polygons must be flat lists of >= 3 x,y pairs"
                )
            kind, geometry = "polygon", polys
        elif ann.get("bbox"):
            kind, geometry = "box", _box(ann["bbox"], path, f"{where} (id {ann_id})")
        else:
            raise AnnotationFormatError(f"{path}: {where} (id {ann_id}) has no segmentation and no bbox")
        out.labels.append(
            RawLabel(
                images[image_id].key,
                cats[cat],
                kind,
                geometry,
                str(ann_id),
                ann.get("object_id"),
                dict(ann.get("attributes") or {}),
            )
        )
    return out


def _box(value, path: Path, where: str) -> list[float]:
    """A COCO ``[x, y, width, height]`` with finite numbers and a positive size; anything else
    is malformed (a negative size is not silently flipped: the tool that wrote it is wrong)."""
    try:
        box = [float(v) for v in value]
    except (TypeError, ValueError):
        box = []
    if len(box) != 4 or not all(math.isfinite(v) for v in box) or box[2] <= 0 or box[3] <= 0:
        raise AnnotationFormatError(f"{path}: {where} bbox must be [x, y, width, height] with width and "
                                    f"height > 0, got {value!r}")
    return box


def _int_or_none(value) -> int | None:
    return None if value in (None, "") else int(value)


def _circle_polygon(center, edge, n: int = 24) -> list[float]:
    cx, cy = center
    r = float(np.hypot(edge[0] - cx, edge[1] - cy))
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return [float(v) for a in angles for v in (cx + r * np.cos(a), cy + r * np.sin(a))]


def read_labelme(path: Path) -> ParsedFile:
    """LabelMe JSON (one image per file): polygon, rectangle and circle shapes; others are counted."""
    data = _load_json(path)
    if not isinstance(data, dict):
        raise AnnotationFormatError(f"{path}: LabelMe file must hold an object")
    key = str(_need(data, "imagePath", path, "the file"))
    shapes = _need(data, "shapes", path, "the file")
    if not isinstance(shapes, list):
        raise AnnotationFormatError(f"{path}: 'shapes' must be a list")
    out = ParsedFile(
        str(path),
        [RawImage(key, _int_or_none(data.get("imageWidth")), _int_or_none(data.get("imageHeight")))],
    )
    for i, shape in enumerate(shapes):
        where = f"shapes[{i}]"
        label = str(_need(shape, "label", path, where))
        points = _need(shape, "points", path, where)
        try:
            pts = np.asarray(points, dtype=float).reshape(-1, 2)
        except (TypeError, ValueError) as exc:
            raise AnnotationFormatError(f"{path}: {where} ({label!r}) points are not x,y pairs") from exc
        kind = shape.get("shape_type") or "polygon"
        if kind == "polygon":
            if len(pts) < 3:
                raise AnnotationFormatError(
                    f"{path}: {where} ({label!r}) polygon has {len(pts)} points (< 3)"
                )
            geometry = [pts.ravel().tolist()]
        elif kind == "rectangle":
            if len(pts) != 2:
                raise AnnotationFormatError(f"{path}: {where} ({label!r}) rectangle needs 2 points")
            (x0, y0), (x1, y1) = pts.min(axis=0), pts.max(axis=0)
            geometry = [[x0, y0, x1, y0, x1, y1, x0, y1]]
        elif kind == "circle":
            if len(pts) != 2:
                raise AnnotationFormatError(f"{path}: {where} ({label!r}) circle needs 2 points")
            geometry = [_circle_polygon(pts[0], pts[1])]
        else:
            out.skipped[f"labelme shape_type {kind!r} (no area)"] = (
                out.skipped.get(f"labelme shape_type {kind!r} (no area)", 0) + 1
            )
            continue
        group = shape.get("group_id")
        out.labels.append(
            RawLabel(
                key,
                label,
                "polygon",
                [[float(v) for v in g] for g in geometry],
                where,
                f"{label}_{group}" if group is not None else None,
                dict(shape.get("flags") or {}),
            )
        )
    return out


def _cvat_mask(el: ET.Element, width: int, height: int) -> dict:
    """CVAT mask: ``rle`` counts (alternating 0/1 runs, row-major) over the box left/top/width/height."""
    counts = [int(v) for v in el.get("rle", "").replace(" ", "").split(",") if v != ""]
    left, top = int(float(el.get("left", 0))), int(float(el.get("top", 0)))
    w, h = int(float(el.get("width", 0))), int(float(el.get("height", 0)))
    if sum(counts) != w * h:
        raise ValueError(f"mask rle covers {sum(counts)} pixels, its box {w}x{h} = {w * h}")
    flat = np.zeros(w * h, np.uint8)
    pos = 0
    for i, n in enumerate(counts):
        if i % 2:
            flat[pos : pos + n] = 1
        pos += n
    full = np.zeros((height, width), np.uint8)
    local = flat.reshape(h, w)
    y1, x1 = min(top + h, height), min(left + w, width)
    full[top:y1, left:x1] = local[: y1 - top, : x1 - left]
    return encode_rle(full)


def read_cvat(path: Path) -> ParsedFile:
    """CVAT for images 1.1 XML: box, polygon and mask elements; polylines and points are counted."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        line, col = exc.position
        raise AnnotationFormatError(f"{path}: invalid XML at line {line} column {col + 1}: {exc}") from exc
    if root.tag != "annotations":
        raise AnnotationFormatError(f"{path}: CVAT root element must be <annotations>, got <{root.tag}>")
    out = ParsedFile(str(path))
    seen = set()
    for im in root.iter("image"):
        name = im.get("name")
        if not name:
            raise AnnotationFormatError(f"{path}: <image id={im.get('id')!r}> has no name")
        width, height = _int_or_none(im.get("width")), _int_or_none(im.get("height"))
        out.images.append(RawImage(name, width, height))
        for j, el in enumerate(im):
            label = el.get("label")
            where = f"<image name={name!r}> element {j} <{el.tag}>"
            if el.tag not in ("box", "polygon", "mask", "polyline", "points", "ellipse"):
                continue
            if not label:
                raise AnnotationFormatError(f"{path}: {where} has no label")
            attrs = {a.get("name"): (a.text or "") for a in el.findall("attribute")}
            try:
                if el.tag == "box":
                    x0, y0, x1, y1 = (float(el.get(k)) for k in ("xtl", "ytl", "xbr", "ybr"))
                    kind, geometry = "polygon", [[x0, y0, x1, y0, x1, y1, x0, y1]]
                elif el.tag == "polygon":
                    pts = [float(v) for p in el.get("points", "").split(";") for v in p.split(",")]
                    if len(pts) < 6 or len(pts) % 2:
                        raise ValueError("points must be >= 3 'x,y' pairs separated by ';'")
                    kind, geometry = "polygon", [pts]
                elif el.tag == "ellipse":
                    cx, cy, rx, ry = (float(el.get(k)) for k in ("cx", "cy", "rx", "ry"))
                    a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
                    kind = "polygon"
                    geometry = [[float(v) for t in a for v in (cx + rx * np.cos(t), cy + ry * np.sin(t))]]
                elif el.tag == "mask":
                    if width is None or height is None:
                        raise ValueError("a mask needs the image's width and height")
                    kind, geometry = "rle", _cvat_mask(el, width, height)
                else:
                    reason = f"cvat <{el.tag}> (no area)"
                    out.skipped[reason] = out.skipped.get(reason, 0) + 1
                    continue
            except (TypeError, ValueError) as exc:
                raise AnnotationFormatError(f"{path}: {where} ({label!r}): {exc}") from exc
            source_id = el.get("id") or f"{name}#{j}"
            if el.get("id") and source_id in seen:
                out.duplicate_ids.append(source_id)
            seen.add(source_id)
            object_id = attrs.pop("object_id", None) or (
                f"{label}_{el.get('group_id')}" if el.get("group_id") else None
            )
            out.labels.append(RawLabel(name, label, kind, geometry, source_id, object_id, attrs))
    return out


IMPORTERS: dict[str, Callable[[Path], ParsedFile]] = {
    "coco": read_coco,
    "labelme": read_labelme,
    "cvat": read_cvat,
}


def read_labels(fmt: str, path: str | Path) -> ParsedFile:
    """Read one file with the importer named ``fmt``."""
    if fmt not in IMPORTERS:
        raise ValueError(f"annotation: unknown format {fmt!r}; one of {sorted(IMPORTERS)}")
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"annotation: label file {str(path)!r} ({fmt}) does not exist")
    return IMPORTERS[fmt](path)
