"""The day map on disk, and its building from frames of known pose (hloc's map steps in one call).

The maps of a traversal, one per feature configuration, are a folder of such folders named by
configuration, with an index (:class:`SfMMaps`). A map is a folder::

    model/            the COLMAP reconstruction (binary), images named by frame_id
    features/         one .npz of local features per map frame (keypoints in OpenCV coordinates)
    frames.parquet    frame_id, features file, pose (x, y, z, qw, qx, qy, qz)
    retrieval.npy     the global descriptor of every map frame, in frames.parquet's order
    map.json          configuration and statistics

:class:`SfMMap` reads it lazily and pickles as its path, so worker processes open it themselves
and the features stay on disk until a query needs them.
"""

from __future__ import annotations

import json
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


def map_camera(frames: pd.DataFrame, cameras: dict, name: str) -> Intrinsics:
    """The one pinhole camera of ``frames`` (column ``camera``) from the raw layout's ``cameras.json``."""
    used = sorted(frames["camera"].astype(str).unique()) if "camera" in frames.columns else []
    if len(used) != 1:
        raise ValueError(f"mapping: {name} has frames of cameras {used}; a map needs exactly one camera")
    if used[0] not in cameras:
        raise ValueError(
            f"mapping: camera {used[0]!r} of {name} is missing from cameras.json (it has {sorted(cameras)})"
        )
    c = cameras[used[0]]
    if str(c.get("model", "PINHOLE")).upper() != "PINHOLE":
        raise ValueError(f"mapping: camera {used[0]!r} is {c.get('model')!r}; the map takes PINHOLE cameras")
    try:
        return Intrinsics(
            int(c["width"]), int(c["height"]), float(c["fx"]), float(c["fy"]), float(c["cx"]), float(c["cy"])
        )
    except KeyError as exc:
        raise ValueError(f"mapping: camera {used[0]!r} in cameras.json lacks {exc.args[0]!r}") from exc


def check_size(image: np.ndarray, intrinsics: Intrinsics, what: str) -> None:
    """Stop when an image's size is not the map camera's."""
    h, w = image.shape[:2]
    if (w, h) != (intrinsics.width, intrinsics.height):
        raise ValueError(
            f"mapping: {what} is {w}x{h} px, the map's camera is {intrinsics.width}x{intrinsics.height} px"
        )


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
    def intrinsics(self) -> Intrinsics:
        c = self.info["camera"]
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


def _extract_map_frame(job: tuple[str, str, str], work: dict) -> tuple[np.ndarray, np.ndarray]:
    """One map frame's features (saved) and global descriptor; ``work``: root, out, conf,
    intrinsics, retrieval."""
    frame_id, rel, file = job
    root, out, conf, intrinsics, retrieval = (
        work[k] for k in ("root", "out", "conf", "intrinsics", "retrieval")
    )
    image = read_frame(root / rel)
    check_size(image, intrinsics, f"map frame {frame_id} ({root / rel})")
    feats = extract(image, conf)
    save_features(out / "features" / file, feats)
    return feats.points, global_descriptor(image, **retrieval)


def _match_map_pair(
    job: tuple[str, str, np.ndarray], *, out: Path, conf: dict, matcher: dict, max_epipolar_px: float
) -> np.ndarray:
    """The matches of one map pair (``conf``'s own matcher, else nearest neighbours with
    ``matcher``'s settings) that lie within ``max_epipolar_px`` of their known epipolar lines."""
    file0, file1, F = job
    f0, f1 = load_features(out / "features" / file0), load_features(out / "features" / file1)
    m = match_features(f0, f1, conf, **matcher)
    if not len(m):
        return m
    err = epipolar_errors(F, to_colmap(f0.points[m[:, 0]]), to_colmap(f1.points[m[:, 1]]))
    return m[err <= max_epipolar_px]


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
    frames: pd.DataFrame, root: str | Path, intrinsics: Intrinsics, out: str | Path, **conf: Any
) -> dict:
    """Build the map of ``frames`` (``frame_id``, ``path`` relative to ``root``, pose columns) into
    the folder ``out``: features, pairs from the poses, matches verified against the known epipolar
    geometry, points triangulated by pycolmap. Returns the statistics written to ``map.json``.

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
    if len(frames) < 2:
        raise ValueError(f"mapping: {name} has {len(frames)} frame(s); a map needs at least 2")
    centres, rotations = poses_of(frames)
    files = [f"{i:06d}.npz" for i in range(len(frames))]
    (out / "features").mkdir(parents=True, exist_ok=True)
    work = {"root": root, "out": out, "conf": conf, "intrinsics": intrinsics, "retrieval": retrieval}
    extracted = list(
        ordered_map(
            partial(_extract_map_frame, work=work),
            zip(frames["frame_id"], frames["path"], files, strict=True),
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
    K = intrinsics.matrix
    extr = [np.c_[r.T, -r.T @ c] for c, r in zip(centres, rotations, strict=True)]
    jobs = ((files[i], files[j], fundamental_from_poses(K, K, extr[i], extr[j])) for i, j in pair_idx)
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
    reference = reference_reconstruction(names, centres, rotations, intrinsics, keypoints)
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
    table = frames[["frame_id", *POSE_COLUMNS]].copy()
    table.insert(1, "features_file", files)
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
    info = {
        "camera": intrinsics.to_dict(),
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
    intrinsics: Intrinsics,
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
        reports[name] = build_map(frames, root, intrinsics, out / name, **options)
    (out / MAPS_INDEX).write_text(json.dumps({"maps": list(confs)}, indent=1))
    return reports
