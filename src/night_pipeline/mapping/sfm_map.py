"""The day map on disk, and its building from frames of known pose (hloc's map steps in one call).

The maps of a traversal, one per feature configuration, are a folder of such folders named by
configuration, with an index (:class:`SfMMaps`). A map is a folder::

    model/            the COLMAP reconstruction (binary), images named by frame_id
    features/         one .npz of local features per map frame (keypoints in OpenCV coordinates)
    pairs.txt         the map's image pairs (hloc's ``pairs-*.txt``, by frame_id)
    matches.h5        their matches verified against the known epipolar geometry (hloc's layout)
    frames.parquet    frame_id, features file, pose (x, y, z, qw, qx, qy, qz)
    retrieval.npy     the global descriptor of every map frame, in frames.parquet's order
    map.json          configuration and statistics

:class:`SfMMap` reads it lazily and pickles as its path, so worker processes open it themselves
and the features stay on disk until a query needs them.
"""

from __future__ import annotations

import json
import logging
import re
import time
from collections.abc import Mapping
from functools import cached_property, lru_cache, partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.frames import read_frame
from night_pipeline.geometry import Intrinsics, quaternion_to_rotation
from night_pipeline.mapping.features import (
    LocalFeatures,
    conf_name,
    extract,
    load_features,
    resolve_conf,
    save_features,
    to_colmap,
)
from night_pipeline.mapping.matching import epipolar_errors, fundamental_from_poses, match_features
from night_pipeline.mapping.pairs import pairs_from_poses
from night_pipeline.mapping.triangulation import map_statistics, reference_reconstruction, triangulate
from night_pipeline.pairing.retrieval import global_descriptor
from night_pipeline.parallel import ordered_map

POSE_COLUMNS = ["x", "y", "z", "qw", "qx", "qy", "qz"]
log = logging.getLogger(__name__)


def poses_of(frames: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Camera centres ``(N, 3)`` and rotations ``R_wc`` ``(N, 3, 3)`` of a frame table."""
    missing = [c for c in POSE_COLUMNS if c not in frames.columns]
    if missing:
        raise ValueError(f"mapping: the frame table lacks pose column(s) {missing}")
    values = frames[POSE_COLUMNS].to_numpy(float)
    bad = ~np.isfinite(values).all(1)
    if bad.any():
        raise ValueError(
            f"mapping: {int(bad.sum())} frame(s) without a pose, e.g. "
            f"{frames['frame_id'].iloc[np.flatnonzero(bad)[:5]].tolist()}"
        )
    return values[:, :3], np.stack([quaternion_to_rotation(q) for q in values[:, 3:]])


def map_cameras(frames: pd.DataFrame, cameras: Mapping, name: str) -> dict[str, dict]:
    """The cameras of ``frames`` (column ``camera``) from the raw layout's ``cameras.json``:
    camera name → entry, any COLMAP model (a benchmark's database may have one camera per image,
    as Aachen's, or one per rig camera, as RobotCar's)."""
    from night_pipeline.formats.colmap_model import entry_params

    used = sorted(frames["camera"].astype(str).unique()) if "camera" in frames.columns else []
    if not used:
        raise ValueError(f"mapping: the frames of {name} name no camera (column 'camera')")
    missing = [u for u in used if u not in cameras]
    if missing:
        raise ValueError(
            f"mapping: camera {missing[0]!r} of {name} is missing from cameras.json ({len(missing)} "
            f"of its {len(used)} cameras are; it has {len(cameras)}, e.g. {sorted(cameras)[:5]})"
        )
    for u in used:
        entry_params(cameras[u], f"mapping: camera {u!r} in cameras.json")
    return {u: dict(cameras[u]) for u in used}


def camera_size(camera: Intrinsics | Mapping) -> tuple[int, int]:
    """``(width, height)`` of pinhole intrinsics or a camera entry."""
    if isinstance(camera, Intrinsics):
        return camera.width, camera.height
    return int(camera["width"]), int(camera["height"])


def check_size(image: np.ndarray, camera: Intrinsics | Mapping, what: str) -> None:
    """Stop when an image's size is not its camera's (pinhole intrinsics or a camera entry)."""
    h, w = image.shape[:2]
    width, height = camera_size(camera)
    if (w, h) != (width, height):
        raise ValueError(f"mapping: {what} is {w}x{h} px, the map's camera is {width}x{height} px")


# camera models without distortion: their pixels need no undistortion for the epipolar check
UNDISTORTED_MODELS = frozenset({"PINHOLE", "SIMPLE_PINHOLE"})


def _camera_matrix(entry: Mapping) -> np.ndarray:
    from night_pipeline.formats.colmap_model import colmap_camera

    return np.asarray(colmap_camera(entry).calibration_matrix(), np.float64)


def undistorted_pixels(entry: Mapping | None, points: np.ndarray) -> np.ndarray:
    """COLMAP pixel coordinates of ``entry``'s camera as its distortion-free pinhole (its
    calibration matrix) would see them; unchanged for a model without distortion (``None`` too)."""
    if entry is None or str(entry.get("model", "PINHOLE")).upper() in UNDISTORTED_MODELS:
        return points
    from night_pipeline.formats.colmap_model import colmap_camera

    camera = colmap_camera(entry)
    rays = np.c_[camera.cam_from_img(np.asarray(points, np.float64).reshape(-1, 2)), np.ones(len(points))]
    pixels = rays @ np.asarray(camera.calibration_matrix(), np.float64).T
    return pixels[:, :2] / pixels[:, 2:]


def frame_cameras(
    frames: pd.DataFrame, cameras: Intrinsics | Mapping[str, Mapping]
) -> tuple[list[str], dict[str, dict]]:
    """Each frame's camera name and the entries by name: one pinhole camera for every frame
    (``Intrinsics``; named by the frames' one ``camera`` if they have one), or each frame's
    ``camera`` column looked up in ``cameras`` (name → entry)."""
    if isinstance(cameras, Intrinsics):
        named = frames["camera"].astype(str).unique() if "camera" in frames.columns else []
        one = str(named[0]) if len(named) == 1 else "camera"
        return [one] * len(frames), {one: cameras.to_dict()}
    if "camera" not in frames.columns:
        raise ValueError("mapping: frames of several cameras need a 'camera' column")
    names = frames["camera"].astype(str).tolist()
    missing = sorted(set(names) - set(cameras))
    if missing:
        raise ValueError(f"mapping: no camera entry for {missing[:5]} (given: {sorted(cameras)[:5]})")
    return names, {n: dict(cameras[n]) for n in sorted(set(names))}


class SfMMap:
    """A map folder (see the module's docstring), read lazily."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._point_ids: dict[str, np.ndarray] = {}

    def __reduce__(self):
        # a worker process unpickles the path and opens the map once per process (and version)
        return (open_map, (str(self.path), _version(self.path)))

    @cached_property
    def info(self) -> dict:
        return json.loads((self.path / "map.json").read_text())

    @cached_property
    def frames(self) -> pd.DataFrame:
        return pd.read_parquet(self.path / "frames.parquet")

    @cached_property
    def reconstruction(self):
        import pycolmap

        return pycolmap.Reconstruction(str(self.path / "model"))

    @cached_property
    def cameras(self) -> dict[str, dict]:
        """Camera name → entry of the map's frames (one, or one per camera of several)."""
        return dict(self.info["cameras"]) if "cameras" in self.info else {"": dict(self.info["camera"])}

    @cached_property
    def camera(self) -> dict | None:
        """The entry of the map's one camera (``None``: the map has several)."""
        return dict(self.info["camera"]) if "camera" in self.info else None

    @cached_property
    def intrinsics(self) -> Intrinsics:
        c = self.info.get("camera")
        if c is None:
            raise ValueError(
                f"mapping: the map at {self.path} has {len(self.cameras)} cameras; a query needs a "
                "camera of its own (cameras.json's, or the query list's)"
            )
        return Intrinsics(int(c["width"]), int(c["height"]), c["fx"], c["fy"], c["cx"], c["cy"])

    @cached_property
    def retrieval_descriptors(self) -> np.ndarray:
        return np.load(self.path / "retrieval.npy")

    @cached_property
    def _image_ids(self) -> dict[str, int]:
        return {image.name: image_id for image_id, image in self.reconstruction.images.items()}

    def features(self, frame_id: str) -> LocalFeatures:
        row = self.frames.index[self.frames["frame_id"] == frame_id]
        return load_features(self.path / "features" / self.frames.at[row[0], "features_file"])

    def points3D_of(self, frame_id: str) -> np.ndarray:
        """The 3-D point id of each keypoint of a map frame (-1: none), kept once computed (a few
        kB a frame, unlike the features, which stay on disk)."""
        if frame_id not in self._point_ids:
            image = self.reconstruction.images[self._image_ids[frame_id]]
            self._point_ids[frame_id] = np.array(
                [p.point3D_id if p.has_point3D() else -1 for p in image.points2D], np.int64
            )
        return self._point_ids[frame_id]

    def xyz(self, point_ids: np.ndarray) -> np.ndarray:
        points = self.reconstruction.points3D
        return np.array([points[int(i)].xyz for i in point_ids], np.float64).reshape(-1, 3)


def _version(path: Path) -> int:
    marker = Path(path) / "map.json"
    return marker.stat().st_mtime_ns if marker.exists() else 0


@lru_cache(maxsize=4)
def open_map(path: str, version: int = 0) -> SfMMap:
    """The map at ``path``, opened once per process for each ``version`` (map.json's mtime)."""
    return SfMMap(path)


def _extract_map_frame(job: tuple[str, str, str, dict], work: dict) -> tuple[np.ndarray, np.ndarray]:
    """One map frame's features (saved) and global descriptor; ``job``: frame id, path, features
    file, its camera's entry; ``work``: root, out, conf, retrieval."""
    frame_id, rel, file, camera = job
    root, out, conf, retrieval = (work[k] for k in ("root", "out", "conf", "retrieval"))
    image = read_frame(root / rel)
    check_size(image, camera, f"map frame {frame_id} ({root / rel})")
    feats = extract(image, conf, name=rel)
    save_features(out / "features" / file, feats)
    return feats.points, global_descriptor(image, **retrieval)


def _match_map_pair(
    job: tuple[str, str, np.ndarray, dict | None, dict | None],
    *,
    out: Path,
    conf: dict,
    matcher: dict,
    max_epipolar_px: float,
) -> np.ndarray:
    """The matches of one map pair (``conf``'s own matcher, else nearest neighbours with
    ``matcher``'s settings) that lie within ``max_epipolar_px`` of their known epipolar lines;
    ``job``: both features files, the fundamental matrix of the cameras' distortion-free pinholes,
    and each camera's entry where it has distortion (its keypoints are undistorted first)."""
    file0, file1, F, camera0, camera1 = job
    f0, f1 = load_features(out / "features" / file0), load_features(out / "features" / file1)
    m = match_features(f0, f1, conf, **matcher)
    if not len(m):
        return m
    p0 = undistorted_pixels(camera0, to_colmap(f0.points[m[:, 0]]))
    p1 = undistorted_pixels(camera1, to_colmap(f1.points[m[:, 1]]))
    return m[epipolar_errors(F, p0, p1) <= max_epipolar_px]


def _write_pairs_and_matches(
    out: Path, pairs: list[tuple[str, str]], matches: Mapping, n_keypoints: np.ndarray, names: list[str]
) -> None:
    """The map's pairs and verified matches in hloc's files (``pairs.txt``, ``matches.h5``), so
    that hloc's triangulation can be run on the map's own inputs. hloc's ``matches0`` holds one
    match a keypoint: a second match of a keypoint (a matcher without the mutual check) is left
    out of the file, not of the map."""
    from night_pipeline.formats.hloc_h5 import write_matches, write_pairs

    if any(any(c.isspace() for c in n) for n in names):
        log.warning("mapping: frame ids with whitespace: the map's pairs.txt and matches.h5 are not written")
        return
    write_pairs(out / "pairs.txt", pairs)
    first = {}
    for pair, m in matches.items():
        _, keep = np.unique(m[:, 0], return_index=True)
        first[pair] = m[np.sort(keep)]
    write_matches(out / "matches.h5", first, dict(zip(names, n_keypoints.tolist(), strict=True)))


# every setting of a map build and its default (``mapping.build`` in parameters_mapping.yml)
BUILD_DEFAULTS: dict[str, Any] = {
    "features": "sift",  # a name of CONFS, or a dict with "base" and overrides
    "matcher": {"ratio": 0.8, "mutual": True},  # nearest neighbours, for confs naming no matcher
    "pairs": {"max_pairs_per_frame": 4},  # updates mapping.pairs.PAIR_DEFAULTS
    "max_epipolar_px": 4.0,  # matches farther from their epipolar line (known poses) are dropped
    "triangulation": {},  # see mapping.triangulation.TRIANGULATION_DEFAULTS
    "retrieval": {},
    "min_points": 100,
    "workers": 1,
    "chunksize": 4,
    "progress": True,
    "name": "map",  # what the messages call the map (its traversal)
}


def build_map(
    frames: pd.DataFrame,
    root: str | Path,
    cameras: Intrinsics | Mapping[str, Mapping],
    out: str | Path,
    **conf: Any,
) -> dict:
    """Build the map of ``frames`` (``frame_id``, ``path`` relative to ``root``, pose columns) into
    the folder ``out``: features, pairs from the poses, matches verified against the known epipolar
    geometry, points triangulated by pycolmap. Returns the statistics written to ``map.json``.

    ``cameras``: one pinhole camera of every frame, or camera name → entry (any COLMAP model) for
    the frames' ``camera`` column; a camera with distortion keeps it (pycolmap triangulates with
    it; the epipolar check undistorts the keypoints), as hloc keeps a reference model's cameras.

    ``conf``: any key of :data:`BUILD_DEFAULTS` (``matcher`` and ``pairs`` update their defaults).
    Raises ``ValueError`` when the map has fewer than ``min_points`` 3-D points (``name`` names it).
    """
    c = checks.with_defaults(BUILD_DEFAULTS, conf, "mapping.build")
    name, progress, workers, chunksize, min_points = (
        c["name"],
        c["progress"],
        c["workers"],
        c["chunksize"],
        c["min_points"],
    )
    started = time.perf_counter()
    out, root = Path(out), Path(root)
    conf = resolve_conf(c["features"])
    matcher = {**BUILD_DEFAULTS["matcher"], **(c["matcher"] or {})}
    # a feature configuration may name its own map pairs (``map_pairs``, e.g. fewer a frame for a
    # learned one, whose matcher costs the most), over mapping.build.pairs
    pairs = {**BUILD_DEFAULTS["pairs"], **(c["pairs"] or {}), **(conf.get("map_pairs") or {})}
    retrieval, max_epipolar_px = dict(c["retrieval"] or {}), c["max_epipolar_px"]
    frames = frames.sort_values("frame_id").reset_index(drop=True)
    # COLMAP's triangulator ignores tracks of two views (as in hloc's triangulation): two frames
    # give no point
    if len(frames) < 3:
        raise ValueError(
            f"mapping: {name} has {len(frames)} frame(s); a map needs at least 3 (COLMAP's "
            "triangulator keeps no point seen by two frames only)"
        )
    centres, rotations = poses_of(frames)
    camera_of, entries = frame_cameras(frames, cameras)
    files = [f"{i:06d}.npz" for i in range(len(frames))]
    (out / "features").mkdir(parents=True, exist_ok=True)
    work = {"root": root, "out": out, "conf": conf, "retrieval": retrieval}
    extracted = list(
        ordered_map(
            partial(_extract_map_frame, work=work),
            zip(frames["frame_id"], frames["path"], files, (entries[n] for n in camera_of), strict=True),
            workers=workers,
            chunksize=chunksize,
            progress={
                "total": len(frames),
                "desc": f"{name}: features",
                "unit": "frame",
                "disable": not progress,
            },
        )
    )
    names = frames["frame_id"].astype(str).tolist()
    keypoints = {n: to_colmap(points) for n, (points, _) in zip(names, extracted, strict=True)}
    n_keypoints = np.array([len(points) for points, _ in extracted])
    np.save(out / "retrieval.npy", np.stack([d for _, d in extracted]).astype(np.float32))

    pair_idx = pairs_from_poses(centres, rotations, **pairs)
    K = {n: _camera_matrix(e) for n, e in entries.items()}
    distorted = {
        n: (e if str(e.get("model", "PINHOLE")).upper() not in UNDISTORTED_MODELS else None)
        for n, e in entries.items()
    }
    extr = [np.c_[r.T, -r.T @ c] for c, r in zip(centres, rotations, strict=True)]
    jobs = (
        (
            files[i],
            files[j],
            fundamental_from_poses(K[camera_of[i]], K[camera_of[j]], extr[i], extr[j]),
            distorted[camera_of[i]],
            distorted[camera_of[j]],
        )
        for i, j in pair_idx
    )
    verified = list(
        ordered_map(
            partial(
                _match_map_pair, out=out, conf=conf, matcher=matcher, max_epipolar_px=float(max_epipolar_px)
            ),
            jobs,
            workers=workers,
            chunksize=chunksize * 4,
            progress={
                "total": len(pair_idx),
                "desc": f"{name}: matches",
                "unit": "pair",
                "disable": not progress,
            },
        )
    )
    matches = {(names[i], names[j]): m for (i, j), m in zip(pair_idx, verified, strict=True) if len(m)}
    reference = reference_reconstruction(
        names, centres, rotations, entries, keypoints, image_cameras=camera_of
    )
    # one thread: multi-threaded triangulation sums in varying order (last-digit differences)
    rec = triangulate(reference, keypoints, matches, **{**(c["triangulation"] or {}), "num_threads": 1})
    stats = map_statistics(rec)
    if stats["points3D"] < min_points:
        raise ValueError(
            f"mapping: the map of {name} has {stats['points3D']} 3-D points, fewer than "
            f"min_points={min_points} ({len(matches)} of {len(pair_idx)} pairs kept matches); "
            "check the traversal's poses, frames and mapping.pairs"
        )
    (out / "model").mkdir(exist_ok=True)
    rec.write(str(out / "model"))
    _write_pairs_and_matches(out, [(names[i], names[j]) for i, j in pair_idx], matches, n_keypoints, names)
    table = frames[["frame_id", *POSE_COLUMNS]].copy()
    table.insert(1, "features_file", files)
    table.insert(2, "camera", camera_of)
    table["keypoints"] = n_keypoints
    table.to_parquet(out / "frames.parquet", index=False)
    stats.update(
        {
            "name": name,
            "features": conf_name(c["features"]),
            "frames": int(len(frames)),
            "pairs": int(len(pair_idx)),
            "pairs_with_verified_matches": int(len(matches)),
            "verified_matches": int(sum(len(m) for m in matches.values())),
            "mean_keypoints": float(n_keypoints.mean()),
        }
    )
    # one camera: "camera" (what a query without its own is localized in); several: "cameras"
    one = next(iter(entries.values())) if len(entries) == 1 else None
    info = {
        **({"camera": one} if one is not None else {"cameras": entries}),
        "features": conf,
        "features_name": conf_name(c["features"]),
        "matcher": matcher,
        "pairs": pairs,
        "retrieval": retrieval,
        "statistics": stats,
    }
    # the folder holds no timing, so the same inputs give the same map files
    (out / "map.json").write_text(json.dumps(info, indent=1, sort_keys=True))
    return {**stats, "seconds": round(time.perf_counter() - started, 2)}


# what the maps folder's index is called; written last, so it marks a finished set of maps
MAPS_INDEX = "map.json"
_NAME = re.compile(r"^[A-Za-z0-9_.+-]+$")


def feature_confs(features: str | list | dict) -> dict[str, str | dict]:
    """``{name: configuration}`` of ``mapping.features``: a ``CONFS`` name, a list of them, or a
    dict from a name of one's own (a folder name) to a configuration. A list's item may also be a
    one-entry dict ``{name: configuration}`` (a profile's list replaces conf/base's whole: YAML
    profiles cannot merge a dict into a list)."""
    if isinstance(features, str):
        features = [features]
    if isinstance(features, Mapping):
        confs = dict(features)
    else:
        items = list(features or [])
        names = [next(iter(i)) if isinstance(i, Mapping) and len(i) == 1 else i for i in items]
        if len(set(map(str, names))) != len(names) or not all(isinstance(n, str) for n in names):
            raise ValueError(
                "mapping.features: a list of distinct configuration names (or one-entry "
                f"{{name: configuration}} dicts), got {items}"
            )
        confs = {n: (i[n] if isinstance(i, Mapping) else n) for n, i in zip(names, items, strict=True)}
    if not confs:
        raise ValueError("mapping.features names no feature configuration")
    for name, conf in confs.items():
        if not _NAME.match(str(name)):
            raise ValueError(f"mapping.features: {name!r} is no folder name (letters, digits, _ . + -)")
        resolve_conf(conf)  # an unknown name or detector stops here, before any map is built
    return confs


class SfMMaps(Mapping):
    """The maps of one traversal, one per feature configuration (``{name: SfMMap}``, in
    ``mapping.features``' order): a folder of map folders named by configuration and the index
    ``map.json`` (their names), written last."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    def __reduce__(self):
        return (SfMMaps, (str(self.path),))

    @cached_property
    def names(self) -> list[str]:
        return list(json.loads((self.path / MAPS_INDEX).read_text())["maps"])

    def __getitem__(self, name: str) -> SfMMap:
        if name not in self.names:
            raise KeyError(f"no map of feature configuration {name!r} (the maps are {self.names})")
        return open_map(str(self.path / name), _version(self.path / name))

    def __iter__(self):
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)


def build_maps(
    frames: pd.DataFrame,
    root: str | Path,
    cameras: Intrinsics | Mapping[str, Mapping],
    out: str | Path,
    features: str | list | dict,
    **build: Any,
) -> dict[str, dict]:
    """One map of ``frames`` per feature configuration (:func:`feature_confs`), each built by
    :func:`build_map` with ``build`` into ``out/<name>``, then the index; returns each map's
    statistics by name."""
    out = Path(out)
    confs = feature_confs(features)
    reports = {}
    for name, conf in confs.items():
        label = f"{build.get('name', 'map')} ({name})"  # what messages and bars call this map
        options = {**build, "features": conf, "name": label}
        reports[name] = build_map(frames, root, cameras, out / name, **options)
    (out / MAPS_INDEX).write_text(json.dumps({"maps": list(confs)}, indent=1))
    return reports
