"""Validation of the synthetic drive's parameters, and the guard that keeps the generator off
data it did not write. Both run before any rendering, so a bad value costs nothing.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from pathlib import Path

from night_pipeline.synthetic.textures import SIGN_DESIGNS
from night_pipeline.synthetic.world import ANNOTATED_CLASSES

PARAMS_FILE = "parameters_synthetic.yml"
DYNAMIC_KEYS = ("parked_cars", "oncoming_cars", "pedestrians", "bicycles")
IMAGE_FORMATS = ("png", "bmp", "tif", "jpg")
# files the catalog writes beside the frames; every one is the generator's own
CATALOG_FILES = re.compile(
    r"^(traversals\.csv|cameras\.json|synthetic_manifest\.json|truth/nearest_day\.csv|"
    r"[^/]+/metadata\.csv|[^/]+/instances_coco\.json)$"
)


MAX_HEADING_OFFSET_DEG = 30.0  # a traversal's own heading: beyond this the day map shares no view


class ParameterError(ValueError):
    """A parameter of the synthetic drive is invalid; the message names it."""


def _fail(key: str, msg: str) -> None:
    raise ParameterError(f"{PARAMS_FILE}: synthetic.{key} {msg}")


def _positive(params: dict, key: str, value, integer: bool = False) -> None:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and value > 0
    if integer:
        ok = ok and float(value).is_integer()
    if not ok:
        _fail(key, f"must be a positive {'integer' if integer else 'number'}, got {value!r}")


def validate(params: dict) -> dict:
    """Check every parameter of the synthetic drive; return them unchanged when valid.

    Raises :class:`ParameterError` naming the first bad parameter: negative or zero sizes,
    traversals without frames, unknown classes or designs, no day or no night traversal.
    """
    for key in ("seed", "image", "camera", "world", "gps", "traversals", "annotation"):
        if key not in params:
            _fail(key, "is missing")
    image = params["image"]
    for key in ("width", "height"):
        _positive(params, f"image.{key}", image.get(key), integer=True)
    _positive(params, "image.hfov_deg", image.get("hfov_deg"))
    if image.get("hfov_deg", 0) >= 170:
        _fail("image.hfov_deg", f"must be below 170, got {image['hfov_deg']}")
    if image.get("channels", 1) not in (1, 3):
        _fail("image.channels", f"must be 1 (grayscale) or 3 (RGB), got {image.get('channels')!r}")
    if image.get("format", "png") not in IMAGE_FORMATS:
        _fail("image.format", f"must be one of {IMAGE_FORMATS}, got {image.get('format')!r}")
    world = params["world"]
    _positive(params, "world.route_length_m", world.get("route_length_m"))
    for key in ("lamp_spacing_m", "texture_px_per_m", "lane_width_m"):
        if key in world:
            _positive(params, f"world.{key}", world[key])
    for key in ("sign_spacing_m", "sign_size_m", "building_length_m", "building_height_m"):
        if key in world:
            lo_hi = world[key]
            if not (isinstance(lo_hi, list | tuple) and len(lo_hi) == 2 and 0 < lo_hi[0] <= lo_hi[1]):
                _fail(f"world.{key}", f"must be [low, high] with 0 < low <= high, got {lo_hi!r}")
    for design in world.get("sign_designs", SIGN_DESIGNS):
        if design not in SIGN_DESIGNS:
            _fail("world.sign_designs", f"has unknown design {design!r}; known: {list(SIGN_DESIGNS)}")
    if len(set(world.get("sign_designs", SIGN_DESIGNS))) < 4:
        _fail("world.sign_designs", "must name at least four designs")
    if params["camera"].get("name", "cam0") in ("", None) or "/" in str(params["camera"].get("name")):
        _fail("camera.name", f"must be a plain folder name, got {params['camera'].get('name')!r}")
    _positive(params, "camera.height_m", params["camera"].get("height_m", 1.4))
    gps = params["gps"]
    for key in ("origin_lat", "origin_lon"):
        if not isinstance(gps.get(key), int | float):
            _fail(f"gps.{key}", f"must be a number, got {gps.get(key)!r}")
    if not 0 <= gps.get("noise_m", 3.0):
        _fail("gps.noise_m", f"must be >= 0, got {gps.get('noise_m')!r}")
    if not 0 <= gps.get("noise_correlation", 0.9) < 1:
        _fail("gps.noise_correlation", f"must be in [0, 1), got {gps.get('noise_correlation')!r}")
    travs = params["traversals"]
    if not isinstance(travs, list) or not travs:
        _fail("traversals", "must be a non-empty list")
    names = set()
    for i, trav in enumerate(travs):
        key = f"traversals[{i}]"
        name = trav.get("name")
        if not name or not re.fullmatch(r"[A-Za-z0-9_\-]+", str(name)):
            _fail(f"{key}.name", f"must be a plain name (letters, digits, _ or -), got {name!r}")
        if name in names:
            _fail(f"{key}.name", f"repeats traversal name {name!r}")
        names.add(name)
        if trav.get("condition") not in ("day", "night"):
            _fail(f"{key}.condition", f"must be 'day' or 'night', got {trav.get('condition')!r}")
        _positive(params, f"{key}.speed_mps", trav.get("speed_mps"))
        _positive(params, f"{key}.frame_interval_s", trav.get("frame_interval_s"))
        start = trav.get("start_offset_m", 0.0)
        if not isinstance(start, int | float) or start < 0:
            _fail(f"{key}.start_offset_m", f"must be >= 0, got {start!r}")
        if start >= world["route_length_m"]:
            _fail(
                f"{key}.start_offset_m",
                f"is {start} m, beyond the {world['route_length_m']} m route: zero frames",
            )
        for field, limit in (
            ("lateral_offset_m", float(world.get("lane_width_m", 3.5))),
            ("heading_offset_deg", MAX_HEADING_OFFSET_DEG),
        ):
            value = trav.get(field, 0.0)
            if not isinstance(value, int | float) or isinstance(value, bool) or abs(value) > limit:
                _fail(f"{key}.{field}", f"must be a number within +-{limit:g}, got {value!r}")
        if trav["speed_mps"] * trav["frame_interval_s"] * 1.1 > world["route_length_m"] - start:
            _fail(f"{key}", "yields fewer than two frames: lower speed_mps or frame_interval_s")
    conditions = {t["condition"] for t in travs}
    if "night" not in conditions:
        _fail("traversals", "has no night traversal; at least one is needed")
    if "day" not in conditions:
        _fail("traversals", "has no day traversal; at least one is needed")
    for key, value in (params.get("dynamic_objects") or {}).items():
        if key not in DYNAMIC_KEYS:
            _fail(f"dynamic_objects.{key}", f"is unknown; known: {list(DYNAMIC_KEYS)}")
        if not isinstance(value, int | float) or value < 0:
            _fail(f"dynamic_objects.{key}", f"must be a number >= 0 per 100 m, got {value!r}")
    classes = params["annotation"].get("classes", list(ANNOTATED_CLASSES))
    for c in classes:
        if c not in ANNOTATED_CLASSES:
            _fail("annotation.classes", f"has unknown class {c!r}; known: {list(ANNOTATED_CLASSES)}")
    if params["annotation"].get("min_area_px", 1) < 1:
        _fail("annotation.min_area_px", f"must be >= 1, got {params['annotation']['min_area_px']}")
    workers = params.get("workers", 1)
    if not isinstance(workers, int) or workers < 1:
        _fail("workers", f"must be an integer >= 1, got {workers!r}")
    return params


def _merge(base: dict, override: dict, path: str, name: str) -> dict:
    """``override`` over ``base``, mappings merged key by key, anything else (a list, such as the
    traversals) replaced; a key ``base`` lacks is an error naming it."""
    out = dict(base)
    for key, value in override.items():
        dotted = f"{path}.{key}" if path else str(key)
        if key not in base:
            _fail(
                f"named_sets.{name}.{dotted}", f"is not a parameter of the drive; known here: {sorted(base)}"
            )
        if dotted == "lighting":  # fields of the renderer's Lighting, whatever conf/base sets
            from dataclasses import fields

            from night_pipeline.synthetic.render import Lighting

            unknown = sorted(set(value or {}) - {f.name for f in fields(Lighting)})
            if unknown:
                _fail(f"named_sets.{name}.lighting", f"has unknown fields {unknown} of render.Lighting")
            out[key] = {**(base[key] or {}), **(value or {})}
        elif isinstance(value, dict) and isinstance(base[key], dict):
            out[key] = _merge(base[key], value, dotted, name)
        else:
            out[key] = value
    return out


def apply_named_set(params: dict) -> dict:
    """The drive's parameters with ``named_set`` (a key of ``named_sets``; null: none) merged over
    them: the harder benchmarks of conf/quality (query traversals a lane aside with their own
    headings, harsher nights) are named blocks of overrides, so the default drive and each hard one
    come from one file. Returns the merged parameters without the two keys."""
    name = params.get("named_set")
    sets = params.get("named_sets") or {}
    base = {k: v for k, v in params.items() if k not in ("named_set", "named_sets")}
    if name is None:
        return base
    if name not in sets:
        _fail("named_set", f"is {name!r}; named_sets has {sorted(sets)}")
    override = sets[name] or {}
    if not isinstance(override, dict):
        _fail(f"named_sets.{name}", f"must be a mapping of overrides, got {override!r}")
    return _merge(base, override, "", str(name))


def check_output_root(root: Path) -> None:
    """Refuse to write where the generator would overwrite or mix with data it did not write.

    ``root`` may be missing or empty, or hold only files listed in the manifest of an earlier
    synthetic run (and the catalog files that run wrote). The root must be writable.
    """
    root = Path(root)
    existing = root.exists() and any(root.iterdir())
    if existing:
        manifest_path = root / "synthetic_manifest.json"
        if not manifest_path.exists():
            raise ParameterError(
                f"{root} holds data the synthetic generator did not write (no synthetic_manifest.json); "
                "it never writes there. To run on that data: kedro run --pipeline from_ingestion; "
                "to generate a drive, set raw_root in conf/<env>/globals.yml to an empty folder."
            )
        owned = set(json.loads(manifest_path.read_text()).get("frames", {}))
        for path in sorted(p for p in root.rglob("*") if p.is_file()):
            rel = path.relative_to(root).as_posix()
            if rel not in owned and not CATALOG_FILES.match(rel) and not path.name.startswith("."):
                raise ParameterError(
                    f"{path} was not written by the synthetic generator; it never overwrites or "
                    f"mixes with such files. Move it, or set raw_root to another folder."
                )
    probe = root
    while not probe.exists():
        probe = probe.parent
    try:
        if not probe.is_dir() or not os.access(probe, os.W_OK):
            raise OSError(f"{probe} is not a writable folder")
        tempfile.TemporaryFile(dir=probe).close()  # read-only mounts pass os.access for root
    except OSError as exc:
        raise ParameterError(f"{PARAMS_FILE}: synthetic.raw_root {root} is not writable ({exc})") from exc


def prune_stale(root: Path, old: dict[str, str], new: dict[str, str]) -> list[str]:
    """Delete frames an earlier synthetic run wrote that this run did not write again."""
    removed = []
    for rel in sorted(set(old) - set(new)):
        path = Path(root) / rel
        if path.is_file():
            path.unlink()
            removed.append(rel)
    return removed
