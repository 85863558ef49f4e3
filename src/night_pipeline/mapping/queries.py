"""Which frames the map localizes, and under which names (the rows of the comparison).

Inputs are named as the table shows them: ``day as is`` for the day control, ``night as is``,
``night as is, <features>`` for a feature-level baseline that converts nothing, ``night → <method>``
for a translation method's converted frame, and composites such as CLAHE frames with the proposed
method's converted sign patches pasted in.

Every night test frame of the stride is a query of every input: a frame an input has no image of
(a method that converted no such frame, e.g. a patch method on a frame pairing did not verify) is a
failure of that input (``input_not_converted``), never a dropped frame, so every input is scored
on the same frames.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.mapping.features import check_matchable, resolve_conf
from night_pipeline.mapping.localize import Query, as_maps
from night_pipeline.mapping.sfm_map import SfMMap, camera_size, check_size
from night_pipeline.pairing.candidates import fixes_to_metres
from night_pipeline.pairing.pairing import gps_origin
from night_pipeline.translation.compose import by_method, paste_patches

DAY = "day as is"
NIGHT = "night as is"

log = logging.getLogger(__name__)


def converted_input(method: str) -> str:
    return f"night → {method}"


def baseline_input(features: str) -> str:
    return f"{NIGHT}, {features}"


def split_converted_keys(keys: Iterable[str]) -> dict[str, set[str]]:
    """``{method: {frame_id}}`` from catalog keys ``<method>/<frame_id>``."""
    return {
        method: set(items)
        for method, items in by_method(dict.fromkeys(keys), "converted_frames", "frame_id").items()
    }


def select_query_frames(
    frame_index: pd.DataFrame,
    data_split: pd.DataFrame,
    *,
    day_traversals: list[str],
    **selection: Any,
) -> pd.DataFrame:
    """Query frames: the ``split`` frames of ``day_traversals`` and every night frame of ``split``
    (whether or not pairing verified it), every ``stride``-th per traversal in frame order, with
    ``place_id`` for resampling; ``selection``: ``stride`` (1), ``split`` (test; ``None``: every
    frame, as a benchmark's submission needs every query)."""
    sel = checks.with_defaults({"stride": 1, "split": "test"}, selection, "map_localization.queries")
    stride, split = sel["stride"], sel["split"]
    if int(stride) < 1:
        raise ValueError(f"map_localization.stride must be >= 1, got {stride!r}")
    unknown_days = sorted(set(day_traversals) - set(frame_index["traversal"]))
    if unknown_days:
        raise ValueError(f"map_localization.day_traversals names {unknown_days}, absent from frame_index")
    in_split = (
        pd.Series(True, index=frame_index.index)
        if split is None
        else frame_index["frame_id"].isin(data_split.loc[data_split["split"] == split, "frame_id"])
    )
    is_day = frame_index["traversal"].isin(day_traversals) & in_split
    is_night = (frame_index["condition"] == "night") & in_split
    frames = frame_index[is_day | is_night].merge(
        data_split[["frame_id", "place_id"]], on="frame_id", how="left"
    )
    frames = frames.sort_values(["traversal", "frame_id"])
    return frames[frames.groupby("traversal").cumcount() % int(stride) == 0].reset_index(drop=True)


@dataclass(frozen=True)
class NotConverted:
    """The source of an input that has no image of a frame, and why."""

    why: str


def _composite_source(fid: str, spec: Mapping[str, str], converted: Mapping[str, set[str]]):
    for role in ("frame", "patches"):
        method = spec[role]
        if method not in converted:  # not fitted (e.g. no training patch): pasting nothing is not it
            return NotConverted(f"{method} converted no frame (not fitted)")
        if fid not in converted[method]:
            return NotConverted(f"{method} converted no frame {fid}")
    return dict(spec)


def query_inputs(
    frames: pd.DataFrame,
    *,
    features: str | dict | None,
    methods: Mapping[str, set[str]],
    baselines: Mapping[str, str],
    composites: Mapping[str, Mapping[str, str]],
) -> list[tuple]:
    """``(frame_id, input name, source, feature configuration)`` for every query. The source is
    ``raw`` (the frame as it is), a method's name (its converted frame), a composite's spec
    ``{"frame": method, "patches": method}``, or :class:`NotConverted` where the input has no image
    of the frame; the configuration is ``features`` (``None``: each map's own) or a baseline's.
    Day frames get ``day as is`` only; night frames every input; ``baselines`` maps a
    baseline's name to its feature configuration; a composite needs a frame of its ``frame`` and
    (when compared) its ``patches`` method."""
    out: list[tuple] = []
    for r in frames.itertuples(index=False):
        if r.condition != "night":
            out.append((r.frame_id, DAY, "raw", features))
            continue
        out.append((r.frame_id, NIGHT, "raw", features))
        out.extend((r.frame_id, baseline_input(name), "raw", conf) for name, conf in baselines.items())
        out.extend(
            (
                r.frame_id,
                converted_input(m),
                m if r.frame_id in ids else NotConverted(f"{m} converted no frame {r.frame_id}"),
                features,
            )
            for m, ids in methods.items()
        )
        out.extend(
            (r.frame_id, name, _composite_source(r.frame_id, spec, methods), features)
            for name, spec in composites.items()
        )
    return out


def _value(item):
    return item() if callable(item) else item


@dataclass(frozen=True)
class QuerySources:
    """Where query images come from: raw frames under ``raw_root``; converted frames
    (``<method>/<frame_id>``); for composites, converted patches (``<method>/<patch_id>``) and the
    patches index that places them; ``cameras``: the raw layout's ``cameras.json`` (name → camera
    entry): each query is localized in its frame's own camera (``None``: in each map's)."""

    raw_root: str | Path
    converted_frames: Mapping
    converted_patches: Mapping | None = None
    patches: pd.DataFrame | None = None
    cameras: Mapping | None = None


def build_queries(frames: pd.DataFrame, inputs: list[tuple], sources: QuerySources) -> Iterator[Query]:
    """:class:`Query` objects for ``inputs`` (from :func:`plan_queries`, or :func:`query_inputs`'
    tuples for every map), converted images loaded one at a time as the queries are consumed (raw
    frames are read by the worker); a configuration ``None`` is each map's own."""
    raw_root, converted_frames = sources.raw_root, sources.converted_frames
    converted_patches, patches = sources.converted_patches, sources.patches
    rows = frames.set_index("frame_id")
    for fid, name, source, conf, *on in inputs:
        r = rows.loc[fid]
        centre = (float(r["x"]), float(r["y"]), float(r["z"]))
        gps = (float(r["gps_east"]), float(r["gps_north"])) if "gps_east" in r else (np.nan, np.nan)
        at = {
            "gps": gps if np.isfinite(gps).all() else None,
            "maps": tuple(on[0]) if on else None,
            "camera": _frame_camera(r, sources.cameras, fid),
        }
        feats = None if conf is None else resolve_conf(conf)
        if isinstance(source, NotConverted):
            yield Query(fid, name, feats, centre, not_converted=source.why, **at)
        elif source == "raw":
            yield Query(fid, name, feats, centre, path=str(Path(raw_root) / r["path"]), **at)
        elif isinstance(source, str):
            image = np.asarray(_value(converted_frames[f"{source}/{fid}"]))
            yield Query(fid, name, feats, centre, image=image, **at)
        else:
            base = np.asarray(_value(converted_frames[f"{source['frame']}/{fid}"]))
            image = paste_converted_patches(base, fid, source["patches"], converted_patches or {}, patches)
            yield Query(fid, name, feats, centre, image=image, **at)


def _frame_camera(row: pd.Series, cameras: Mapping | None, frame_id: str) -> dict | None:
    """A frame's own camera entry from ``cameras`` by its ``camera`` column (``None`` without)."""
    if cameras is None or "camera" not in row or pd.isna(row["camera"]):
        return None
    name = str(row["camera"])
    if name not in cameras:
        raise ValueError(
            f"map_localization: camera {name!r} of query {frame_id} is missing from cameras.json "
            f"(it has {sorted(cameras)})"
        )
    return dict(cameras[name])


def paste_converted_patches(
    frame: np.ndarray, frame_id: str, method: str, converted_patches: Mapping, patches: pd.DataFrame | None
) -> np.ndarray:
    """``frame`` with ``method``'s converted test patches of ``frame_id`` pasted at their places."""
    if patches is None:
        raise ValueError("map_localization.composites need the patches index")
    rows = patches[(patches["split"] == "test") & (patches["night_frame_id"] == frame_id)].sort_values(
        "patch_id"
    )
    images, origins = [], []
    for r in rows.itertuples(index=False):
        key = f"{method}/{r.patch_id}"
        if key not in converted_patches:
            raise ValueError(f"map_localization.composites: converted_patches has no {key!r}")
        images.append(np.asarray(_value(converted_patches[key])))
        origins.append((int(r.patch_x0), int(r.patch_y0)))
    return paste_patches(frame, images, origins)


# every setting of the query plan and its default (``map_localization.queries``)
QUERY_DEFAULTS: dict[str, Any] = {
    "features": None,  # None: each map's own configuration
    "day_traversals": [],  # day traversals whose test frames are the day control
    "stride": 1,
    "methods": None,  # None: every method that converted frames
    "baselines": {},  # name -> feature configuration, on the raw night frames
    "composites": {},  # name -> {frame: <method>, patches: <method>}
    "split": "test",
}


def plan_queries(  # noqa: PLR0913  (data, not settings: the frames, split, images, maps, cameras)
    frame_index: pd.DataFrame,
    data_split: pd.DataFrame,
    converted_frames: Mapping,
    sfm: SfMMap | Mapping[str, SfMMap],
    *,
    with_patches: bool = True,
    cameras: Mapping | None = None,
    **conf: Any,
) -> tuple[pd.DataFrame, list[tuple]]:
    """The query frames (:func:`select_query_frames`, with each frame's GPS fix in metres at the
    maps' origin, :func:`gps_metres`) and their inputs: :func:`query_inputs`' tuples with the
    names of the maps each is localized against appended; ``sfm``: one map or ``{name: map}``
    (one per feature configuration, :class:`~night_pipeline.mapping.sfm_map.SfMMaps`); ``conf``:
    any key of :data:`QUERY_DEFAULTS`.

    Every night frame of the split is queried with every input (an input without an image of it
    fails, see the module's docstring), so every input is tested on the same frames, against every
    map. ``features`` (``None``) leaves each map its own configuration, which it then must match
    (:func:`~night_pipeline.mapping.features.check_matchable`); a baseline is localized against
    the maps its configuration can match (an ORB map cannot be queried with SIFT), and one that
    matches none is left out with a log line; so are the composites when ``with_patches`` is
    false (a drive without instance labels has no patches to paste). ``cameras`` (cameras.json,
    or a query list's entries): each query's own camera by its frame's ``camera``; a query without
    one is localized in the maps' camera (they must have one). Frames of a size other than their
    camera's stop the run here, before any work."""
    c = checks.with_defaults(QUERY_DEFAULTS, conf, "map_localization.queries")
    methods, baselines, composites, features = c["methods"], c["baselines"], c["composites"], c["features"]
    maps = as_maps(sfm)
    if not maps:
        raise ValueError("map_localization: no map to localize against (sfm_maps is empty)")
    first = next(iter(maps.values()))
    for name, m in maps.items():
        if m.cameras != first.cameras:
            raise ValueError(
                f"map_localization: the maps' cameras differ ({name}: {_said(m.cameras)}, "
                f"{next(iter(maps))}: {_said(first.cameras)}); maps of one traversal share its cameras"
            )
        if features is not None:
            check_matchable(features, m.info["features"], f"map_localization.queries.features (map {name})")
    per_method = split_converted_keys(converted_frames)
    fitted = set(per_method)
    unknown = sorted(set().union(*per_method.values()) - set(frame_index["frame_id"]))
    if unknown:
        raise ValueError(
            f"converted_frames holds {len(unknown)} frame(s) not in frame_index, e.g. {unknown[:5]}"
        )
    if methods is not None:
        absent = sorted(set(methods) - set(per_method))
        if absent:
            raise ValueError(
                f"map_localization.methods names {absent}, absent from converted_frames "
                f"(it has {sorted(per_method)})"
            )
        per_method = {m: per_method[m] for m in methods}
    composites = dict(composites or {})
    if composites and not with_patches:
        log.info("map_localization: composites %s left out: there are no patches", sorted(composites))
        composites = {}
    for name, spec in composites.items():
        if set(spec) != {"frame", "patches"} or spec["frame"] not in per_method:
            raise ValueError(
                f"map_localization.composites.{name}: needs {{frame: <method>, patches: <method>}} "
                f"with frame among {sorted(per_method)}, got {dict(spec)}"
            )
        if spec["patches"] in fitted and spec["patches"] not in per_method:
            raise ValueError(
                f"map_localization.composites.{name}: its patches method {spec['patches']!r} is left "
                f"out by map_localization.methods {sorted(per_method)}; name it there too"
            )
    frames = select_query_frames(
        frame_index,
        data_split,
        day_traversals=list(c["day_traversals"] or []),
        stride=c["stride"],
        split=c["split"],
    )
    camera_of = _query_cameras(frames, cameras, first)
    sizes = np.array([camera_size(camera_of[f]) for f in frames["frame_id"]]).reshape(-1, 2)
    wrong = np.flatnonzero((frames[["width", "height"]].to_numpy(int) != sizes).any(axis=1))
    if len(wrong):
        r = frames.iloc[wrong[0]]
        camera = camera_of[r["frame_id"]]
        whose = "the map's camera" if camera is first.camera else f"its camera {r['camera']!r}"
        raise ValueError(
            f"map_localization: {len(wrong)} query frame(s) are not their camera's size, e.g. "
            f"{r['frame_id']} is {r['width']}x{r['height']} px, {whose} "
            f"{camera['width']}x{camera['height']} px"
        )
    for method, ids in per_method.items():
        first_id = sorted(ids & set(frames["frame_id"]))[:1]
        for fid in first_id:
            image = np.asarray(_value(converted_frames[f"{method}/{fid}"]))
            check_size(image, camera_of[fid], f"converted frame {method}/{fid}")
    on = {}  # the maps each baseline is localized against (every other input: every map)
    for name, bconf in dict(baselines or {}).items():
        on[baseline_input(name)] = tuple(n for n, m in maps.items() if _matchable(bconf, m.info["features"]))
        if not on[baseline_input(name)]:
            log.info("map_localization: baseline %r matches no map (%s): left out", name, list(maps))
    inputs = query_inputs(
        frames,
        features=features,
        methods=per_method,
        baselines={n: b for n, b in dict(baselines or {}).items() if on[baseline_input(n)]},
        composites=composites,
    )
    inputs = [(*row, on.get(row[1], tuple(maps))) for row in inputs]
    east_north = gps_metres(frames, map_gps_origin(frame_index, maps))
    return frames.assign(gps_east=east_north[:, 0], gps_north=east_north[:, 1]), inputs


def _said(cameras: Mapping) -> str:
    return f"{len(cameras)} camera(s), e.g. {dict(list(cameras.items())[:1])}"


def _query_cameras(frames: pd.DataFrame, cameras: Mapping | None, sfm: SfMMap) -> dict[str, dict]:
    """Each query frame's camera entry: its own (:func:`_frame_camera`), else the map's one."""
    out = {}
    for _, r in frames.iterrows():
        own = _frame_camera(r, cameras, r["frame_id"])
        if own is None and sfm.camera is None:
            raise ValueError(
                f"map_localization: query {r['frame_id']} has no camera of its own (cameras.json) "
                f"and the maps have {len(sfm.cameras)} cameras: which one it was taken with is unknown"
            )
        out[r["frame_id"]] = own if own is not None else sfm.camera
    return out


def _matchable(conf: str | dict, map_conf: str | dict) -> bool:
    try:
        check_matchable(conf, map_conf, "a baseline")
    except ValueError:
        return False
    return True


def map_gps_origin(
    frame_index: pd.DataFrame, sfm: SfMMap | Mapping[str, SfMMap]
) -> tuple[float, float] | None:
    """The origin GPS-prior retrieval projects fixes at: the mean valid fix of the maps' frames
    (one map or ``{name: map}``; ``None`` when none has one, or ``frame_index`` has no GPS)."""
    if not {"latitude", "longitude", "gps_valid"} <= set(frame_index.columns):
        return None
    ids = set().union(*(set(m.frames["frame_id"]) for m in as_maps(sfm).values()))
    rows = frame_index[frame_index["frame_id"].isin(ids)]
    return gps_origin(rows.assign(gps_valid=rows["gps_valid"].fillna(False).astype(bool)))


def gps_metres(frames: pd.DataFrame, origin: tuple[float, float] | None) -> np.ndarray:
    """``(N, 2)`` east/north metres of the rows' GPS fixes at ``origin``; NaN where a row has no
    valid fix (or there is no origin)."""
    out = np.full((len(frames), 2), np.nan)
    if origin is None or not {"latitude", "longitude", "gps_valid"} <= set(frames.columns):
        return out
    valid = frames["gps_valid"].fillna(False).astype(bool).to_numpy() & np.isfinite(
        frames[["latitude", "longitude"]].to_numpy(float)
    ).all(axis=1)
    if valid.any():
        lat, lon = (frames.loc[valid, c].to_numpy(float) for c in ("latitude", "longitude"))
        out[valid] = fixes_to_metres(lat, lon, origin)
    return out


def map_gps_positions(
    frame_index: pd.DataFrame, sfm: SfMMap | Mapping[str, SfMMap], retrievals: Iterable[str] = ("gps_prior",)
) -> dict[str, np.ndarray] | None:
    """Each map's frames' own fixes (``{name: (N, 2)}``, one map or ``{name: map}``) in metres at
    :func:`map_gps_origin`, in the rows of its ``frames`` (NaN without a valid fix), for GPS-prior
    retrieval; ``None`` when ``retrievals`` does not ask for it, or when no map frame has a valid
    fix (a WARNING line: then every query fails GPS-prior retrieval with ``no_gps_fix``, as a
    drive without GPS would, e.g. Aachen's)."""
    if "gps_prior" not in retrievals:
        return None
    maps = as_maps(sfm)
    origin = map_gps_origin(frame_index, maps)
    if origin is None:
        log.warning(
            "map_localization: retrievals names gps_prior, but no frame of the maps has a valid GPS "
            "fix in frame_index: every query fails it (no_gps_fix)"
        )
        return None
    out = {}
    for name, m in maps.items():
        rows = m.frames[["frame_id"]].merge(frame_index, on="frame_id", how="left", validate="one_to_one")
        out[name] = gps_metres(rows, origin)
    return out
