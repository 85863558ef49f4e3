"""Localization of one query against the map, as hloc's ``localize_sfm.py``: the query's features
matched to those of the retrieved map frames, the matched map keypoints lifted to their 3-D
points, and the pose from ``pycolmap.estimate_and_refine_absolute_pose`` (LO-RANSAC + refinement).

A query without a pose is a :class:`QueryResult` with ``status == "failed"`` and its reason,
never an exception; its record also holds hloc's fallback pose (that of its top retrieved map frame,
``fallback_*``), which the (5 m, 10°) shares ``*_with_fallback`` count as published benchmarks do.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from functools import partial
from typing import Any

import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.frames import read_frame
from night_pipeline.geometry import rotation_to_quaternion
from night_pipeline.mapping.features import (
    HLOC_H5,
    LocalFeatures,
    check_matchable,
    conf_name,
    extract,
    resolve_conf,
    to_colmap,
)
from night_pipeline.mapping.matching import match_features
from night_pipeline.mapping.sfm_map import SfMMap, check_size
from night_pipeline.mapping.triangulation import colmap_camera as pinhole_camera
from night_pipeline.pairing.retrieval import global_descriptor, top_k
from night_pipeline.parallel import ordered_map

TOO_FEW_MATCHES = "too_few_2d3d_matches"
NO_POSE = "ransac_found_no_pose"
TOO_FEW_INLIERS = "too_few_inliers"
NO_GPS_FIX = "no_gps_fix"  # GPS-prior retrieval of a frame without a valid fix: nothing retrieved
NOT_CONVERTED = "input_not_converted"  # the input has no image of this frame (e.g. no verified pair)
NO_TRUE_POSE = "no_true_pose"  # oracle retrieval of a query without a true pose (a benchmark's)
# an input given as pixels only (a converted frame) against a map whose features come from a file
NOT_IN_FEATURES_FILE = "not_in_features_file"
FAILURE_REASONS = (
    TOO_FEW_MATCHES, NO_POSE, TOO_FEW_INLIERS, NO_GPS_FIX, NOT_CONVERTED, NO_TRUE_POSE, NOT_IN_FEATURES_FILE,
)  # fmt: skip
RETRIEVALS = ("gps_prior", "global", "oracle")
POSE = ["x", "y", "z", "qw", "qx", "qy", "qz"]


@dataclass
class QueryResult:
    """Pose (camera centre ``x, y, z`` and ``R_wc`` quaternion, NaN when failed) and diagnostics."""

    status: str
    reason: str = ""
    matches_2d3d: int = 0
    inliers: int = 0
    pose: list = field(default_factory=lambda: [float("nan")] * 7)

    def record(self) -> dict:
        d = asdict(self)
        pose = d.pop("pose")
        return {**d, **dict(zip(POSE, pose, strict=True))}


def retrieve(sfm: SfMMap, descriptor: np.ndarray, k: int) -> list[str]:
    """The ``k`` map frames whose global descriptors are most similar to ``descriptor``."""
    idx, _ = top_k(descriptor, sfm.retrieval_descriptors, int(k))
    return sfm.frames["frame_id"].iloc[idx].astype(str).tolist()


def retrieve_nearest(sfm: SfMMap, centre: np.ndarray, k: int) -> list[str]:
    """Oracle retrieval: the ``k`` map frames nearest the query's true camera centre."""
    d = np.linalg.norm(sfm.frames[["x", "y", "z"]].to_numpy(float) - np.asarray(centre, float), axis=1)
    return sfm.frames["frame_id"].iloc[np.argsort(d, kind="stable")[: int(k)]].astype(str).tolist()


def retrieve_by_gps(sfm: SfMMap, map_gps: np.ndarray, fix: np.ndarray, k: int) -> list[str]:
    """GPS-prior retrieval: the ``k`` map frames whose own fixes (``map_gps``, ``(N, 2)`` metres in
    the rows of ``sfm.frames``, NaN without a valid fix) lie nearest the query's fix ``fix``, both
    projected at one origin (what a vehicle's receiver gives; no true pose involved)."""
    d = np.linalg.norm(np.asarray(map_gps, float) - np.asarray(fix, float), axis=1)
    order = np.argsort(np.where(np.isfinite(d), d, np.inf), kind="stable")
    order = order[np.isfinite(d[order])][: int(k)]
    return sfm.frames["frame_id"].iloc[order].astype(str).tolist()


# the settings of each step of localizing one query, and their defaults (hloc's confs: one dict per
# step; ``map_localization.localize`` in parameters_map_localization.yml names what differs)
MATCH_DEFAULTS: dict[str, Any] = {"ratio": 0.8, "mutual": True}  # descriptor matching to map frames
POSE_DEFAULTS: dict[str, Any] = {"max_error_px": 12.0, "min_matches": 12, "min_inliers": 12}  # PnP
QUERY_DEFAULTS: dict[str, Any] = {"k": 20, "retrievals": RETRIEVALS, "match": {}, "pose": {}}


def matches_2d3d(
    query: LocalFeatures, sfm: SfMMap, map_frames: list[str], cache: dict | None = None, **match: Any
) -> tuple[np.ndarray, np.ndarray]:
    """2-D query points (COLMAP pixel coordinates) and the 3-D map points they match, through every
    map frame in ``map_frames``; a query keypoint matched to one 3-D point twice counts once.
    ``cache`` (a dict kept for one query) saves matching a map frame twice, e.g. for two retrievals.
    ``match``: the keys of :data:`MATCH_DEFAULTS`."""
    match = checks.with_defaults(MATCH_DEFAULTS, match, "map_localization.localize.match")
    pairs: set[tuple[int, int]] = set()
    cache = {} if cache is None else cache
    for fid in map_frames:
        if fid not in cache:
            ids = sfm.points3D_of(fid)
            # the map configuration's own matcher (LightGlue for learned features), else these settings
            m = match_features(query, sfm.features(fid), sfm.info["features"], **match)
            m = m[ids[m[:, 1]] >= 0]
            cache[fid] = list(zip(m[:, 0].tolist(), ids[m[:, 1]].tolist(), strict=True))
        pairs.update(cache[fid])
    if not pairs:
        return np.empty((0, 2)), np.empty((0, 3))
    q_idx, p_ids = (np.array(v) for v in zip(*sorted(pairs), strict=True))
    return to_colmap(query.points[q_idx]), sfm.xyz(p_ids)


def query_camera(camera: Mapping | None, sfm: SfMMap, where: str = "query"):
    """The ``pycolmap.Camera`` a query is localized in: its own ``camera`` entry (cameras.json's
    or the query list's; any COLMAP model, e.g. SIMPLE_RADIAL or OPENCV with distortion), else
    the map's camera (a map from photos alone may have a SIMPLE_RADIAL one)."""
    from night_pipeline.formats.colmap_model import colmap_camera

    if camera is None:
        camera = _map_camera_entry(sfm)
        if camera is None:
            return pinhole_camera(sfm.intrinsics)
    return colmap_camera(camera, where=where)


def _map_camera_entry(sfm: SfMMap) -> dict | None:
    """The map's camera entry where it is not PINHOLE (``None``: its pinhole ``intrinsics``)."""
    info = getattr(sfm, "info", None)
    entry = (info or {}).get("camera")
    if entry is None or str(entry.get("model", "PINHOLE")).upper() == "PINHOLE":
        return None
    return dict(entry)


def check_query_size(image: np.ndarray, camera: Mapping | None, sfm: SfMMap, what: str) -> None:
    """Stop when a query image's size is not its camera's (its own, else the map's)."""
    if camera is None:
        camera = _map_camera_entry(sfm)
        if camera is None:
            check_size(image, sfm.intrinsics, what)
            return
    h, w = image.shape[:2]
    if (w, h) != (int(camera["width"]), int(camera["height"])):
        raise ValueError(
            f"mapping: {what} is {w}x{h} px, its camera ({camera.get('model', 'PINHOLE')}) is "
            f"{int(camera['width'])}x{int(camera['height'])} px: the wrong camera for this image"
        )


def estimate_pose(
    points2d: np.ndarray, points3d: np.ndarray, sfm: SfMMap, camera: Mapping | None = None, **pose: Any
) -> QueryResult:
    """Absolute pose from 2-D–3-D correspondences (pycolmap LO-RANSAC and refinement, the camera
    fixed) in the query's own ``camera`` entry (any COLMAP model: pycolmap applies its
    distortion), else the map's camera (:func:`query_camera`); ``pose``: the keys of
    :data:`POSE_DEFAULTS`."""
    import pycolmap

    pose = checks.with_defaults(POSE_DEFAULTS, pose, "map_localization.localize.pose")
    max_error_px, min_matches, min_inliers = pose["max_error_px"], pose["min_matches"], pose["min_inliers"]

    n = len(points2d)
    if n < max(4, min_matches):
        return QueryResult("failed", TOO_FEW_MATCHES, matches_2d3d=n)
    options = pycolmap.AbsolutePoseEstimationOptions()
    options.ransac.max_error = float(max_error_px)
    options.ransac.random_seed = 0
    ret = pycolmap.estimate_and_refine_absolute_pose(
        np.ascontiguousarray(points2d, np.float64),
        np.ascontiguousarray(points3d, np.float64),
        query_camera(camera, sfm),
        options,
    )
    if ret is None:
        return QueryResult("failed", NO_POSE, matches_2d3d=n)
    inliers = int(ret["num_inliers"])
    if inliers < min_inliers:
        return QueryResult("failed", TOO_FEW_INLIERS, matches_2d3d=n, inliers=inliers)
    world_from_cam = ret["cam_from_world"].inverse()
    R_wc = world_from_cam.rotation.matrix()
    pose = [*np.asarray(world_from_cam.translation, float).tolist(), *rotation_to_quaternion(R_wc).tolist()]
    return QueryResult("localized", matches_2d3d=n, inliers=inliers, pose=pose)


def localize(
    query: LocalFeatures,
    sfm: SfMMap,
    map_frames: list[str],
    cache: dict | None = None,
    camera: Mapping | None = None,
    **options: Any,
) -> QueryResult:
    """The pose of one query from its features and its retrieved map frames, in its own
    ``camera`` entry (``None``: the map's); ``options``: keys of :data:`MATCH_DEFAULTS` and of
    :data:`POSE_DEFAULTS`."""
    match = {k: v for k, v in options.items() if k in MATCH_DEFAULTS}
    p2d, p3d = matches_2d3d(query, sfm, map_frames, cache, **match)
    rest = {k: v for k, v in options.items() if k not in MATCH_DEFAULTS}
    return estimate_pose(p2d, p3d, sfm, camera, **rest)


@dataclass(frozen=True)
class Query:
    """One image to localize: a frame as it is (``path``) or as converted (``image``), with the
    feature configuration to use (``None``: each map's own), its true camera centre (for oracle
    retrieval only) and its own GPS fix in metres at the maps' GPS origin (``None``: no valid fix).
    ``maps``: the names of the maps to localize it against (``None``: every one given).
    ``not_converted``: the input has no image of this frame (why, in words); the query then fails
    without any work. ``camera``: its own camera entry (cameras.json's camera of its frame, or the
    query list's intrinsics; any COLMAP model, distortion included); ``None``: each map's camera."""

    frame_id: str
    input: str
    features: dict | None
    centre: tuple[float, float, float]
    path: str | None = None
    image: np.ndarray | None = None
    gps: tuple[float, float] | None = None
    not_converted: str | None = None
    maps: tuple[str, ...] | None = None
    camera: Mapping | None = None


def check_retrievals(retrievals: Iterable[str]) -> list[str]:
    """The retrieval names, each one of :data:`RETRIEVALS` (a clear error otherwise)."""
    retrievals = list(retrievals)
    unknown = [r for r in retrievals if r not in RETRIEVALS]
    if unknown or not retrievals:
        raise ValueError(
            f"map_localization.localize.retrievals: {unknown or retrievals} not among {list(RETRIEVALS)}"
        )
    return retrievals


def as_maps(sfm: SfMMap | Mapping[str, SfMMap]) -> dict[str, SfMMap]:
    """``{name: map}``: a mapping of maps as it is (e.g. :class:`~night_pipeline.mapping.sfm_map.SfMMaps`),
    one map under its feature configuration's name."""
    if isinstance(sfm, SfMMap):
        return {conf_name(sfm.info["features"]): sfm}
    return {str(name): sfm[name] for name in sfm}


def _key(value: Any) -> str:
    return json.dumps(value, sort_keys=True, default=str)


def localize_query(
    query: Query,
    sfm: SfMMap | Mapping[str, SfMMap],
    map_gps: np.ndarray | Mapping[str, np.ndarray] | None = None,
    **options: Any,
) -> list[dict]:
    """Localize one query against each map (``sfm``: one map or ``{name: map}``, of which those
    ``query.maps`` names) with each retrieval (``gps_prior``: the map frames whose fixes lie nearest
    the query's own fix, ``map_gps`` the map frames' fixes as in :func:`retrieve_by_gps`, by map
    name for several maps; ``global``: the map frames of most similar global descriptor, computed on
    the input as given with the map's own descriptor settings; ``oracle``: the map frames nearest
    its true position). The image is read once and its features extracted once per feature
    configuration (the map's own unless ``query.features`` names one, which must be matchable
    with the map's: :func:`~night_pipeline.mapping.features.check_matchable`), shared by every
    retrieval and by maps of one configuration. One record per map and retrieval (``features``:
    the map's name), with hloc's fallback pose (the top retrieved map frame's) when it fails. A
    query without a fix fails GPS-prior retrieval with :data:`NO_GPS_FIX`, one without a true
    position oracle retrieval with :data:`NO_TRUE_POSE`; one that is
    ``not_converted`` fails every retrieval with :data:`NOT_CONVERTED`. ``options``: the keys of
    :data:`QUERY_DEFAULTS` (``k`` map frames retrieved; ``match`` and ``pose`` settings)."""
    o = checks.with_defaults(QUERY_DEFAULTS, options, "map_localization.localize")
    k = checks.integer("map_localization.localize.k", o["k"], 1)
    retrievals, match, pose = check_retrievals(o["retrievals"]), o["match"], o["pose"]
    maps = as_maps(sfm)
    names = list(maps) if query.maps is None else list(query.maps)
    absent = [n for n in names if n not in maps]
    if absent:
        raise ValueError(
            f"query {query.input!r} of {query.frame_id} names maps {absent}; the maps are {list(maps)}"
        )
    if map_gps is not None and not isinstance(map_gps, Mapping):
        map_gps = dict.fromkeys(maps, map_gps)
    what = f"query {query.input!r} of {query.frame_id}"
    image = None
    if query.not_converted is None:
        image = query.image if query.image is not None else read_frame(query.path)
    extracted: dict[str, LocalFeatures] = {}  # by configuration: once per query
    described: dict[str, np.ndarray] = {}  # global descriptors by their settings
    out = []
    for name in names:
        m = maps[name]
        conf = m.info["features"] if query.features is None else query.features
        feats, unavailable = None, NOT_CONVERTED
        if image is not None:
            check_query_size(image, query.camera, m, what)
            check_matchable(conf, m.info["features"], what)
            if resolve_conf(conf)["detector"] == HLOC_H5 and query.path is None:
                unavailable = NOT_IN_FEATURES_FILE  # a features file holds images by name only
            else:
                if _key(conf) not in extracted:
                    extracted[_key(conf)] = extract(image, conf, name=query.path)
                feats = extracted[_key(conf)]
        poses = m.frames.set_index("frame_id")[POSE]
        gps = None if map_gps is None else map_gps.get(name)

        def retrieved(how: str, m: SfMMap = m, gps: np.ndarray | None = gps) -> list[str]:
            if how == "global":
                settings = _key(m.info["retrieval"])
                if settings not in described:
                    described[settings] = global_descriptor(image, **m.info["retrieval"])
                return retrieve(m, described[settings], k)
            if how == "oracle":
                centre = np.asarray(query.centre, float)
                return retrieve_nearest(m, centre, k) if np.isfinite(centre).all() else []
            if query.gps is None or gps is None:
                return []
            return retrieve_by_gps(m, gps, np.asarray(query.gps), k)

        cache: dict = {}  # 2-D–3-D matches of this map's frames, shared by the retrievals
        for how in retrievals:
            if feats is None:
                frames, res = [], QueryResult("failed", unavailable)
            else:
                frames = retrieved(how)
                res = (
                    localize(feats, m, frames, cache, query.camera, **(match or {}), **(pose or {}))
                    if frames
                    else QueryResult("failed", NO_TRUE_POSE if how == "oracle" else NO_GPS_FIX)
                )
            fallback = poses.loc[frames[0]].tolist() if frames and res.status != "localized" else [np.nan] * 7
            out.append(
                {
                    "frame_id": query.frame_id,
                    "input": query.input,
                    "features": name,
                    "retrieval": how,
                    "keypoints": len(feats) if feats is not None else 0,
                    "retrieved": " ".join(frames),
                    **res.record(),
                    **{f"fallback_{c}": float(v) for c, v in zip(POSE, fallback, strict=True)},
                }
            )
    return out


def localize_queries(
    queries: Iterable[Query],
    sfm: SfMMap | Mapping[str, SfMMap],
    total: int | None = None,
    map_gps: np.ndarray | Mapping[str, np.ndarray] | None = None,
    **options: Any,
) -> pd.DataFrame:
    """Every query localized (:func:`localize_query` against ``sfm``, one map or ``{name: map}``,
    with ``map_gps`` and ``options``) in order, one row per query, map and retrieval; ``workers``
    processes (1), ``chunksize`` queries per task (4) and ``progress`` (a bar over ``total``
    queries) are taken from ``options`` first."""
    workers, chunksize = options.pop("workers", 1), options.pop("chunksize", 4)
    progress = options.pop("progress", True)
    bar = {"total": total, "desc": "map localization", "unit": "query", "disable": not progress}
    per_query = ordered_map(
        partial(localize_query, sfm=as_maps(sfm), map_gps=map_gps, **options),
        queries,
        workers=workers,
        chunksize=chunksize,
        progress=bar,
    )
    return pd.DataFrame([rec for recs in per_query for rec in recs])
