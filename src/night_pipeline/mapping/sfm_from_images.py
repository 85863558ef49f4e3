"""A map from photos alone, as hloc's ``reconstruction.main``: local features of every image
(``mapping.features``), image pairs (exhaustive, sequential or by global retrieval), matches
written into a COLMAP database, pycolmap's geometric verification and incremental mapping.

The reconstruction is scale-free, in a frame of its own. Where positions of some images are known
(GPS fixes, or the truth of a synthetic drive), :func:`align` estimates the similarity
(Umeyama's closed form, or pycolmap's RANSAC over it for noisy fixes) that carries it onto them,
and :func:`camera_errors` measures each camera's distance from its known position after it.

The output folder is a map folder as :mod:`night_pipeline.mapping.sfm_map` writes one (``model/``,
``features/``, ``frames.parquet`` of the registered images, ``retrieval.npy``, ``map.json``), plus
COLMAP's ``database.db`` and the ``pairs.txt`` matched (hloc's layout), so that
:mod:`night_pipeline.mapping.localize` localizes queries against it like against a map of known
poses (in the map's camera, of any COLMAP model, or each query's own), and
:func:`register_queries` registers queries of any camera model, each registered or refused with
its reason. ``map.json`` says ``"scale_free": true`` until a similarity to metres is applied.
:func:`reconstruct_maps` makes the mapping pipeline's ``sfm_maps`` this way for a map traversal
without poses (one map per feature configuration, aligned to the frames' poses or GPS fixes).

Run it on a folder of photos::

    python -m night_pipeline.mapping.sfm_from_images <images> <out> [--features sift_hloc]
        [--pairs exhaustive|sequential|retrieval] [--camera "PINHOLE w h fx fy cx cy"]
        [--queries <names...>]
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.formats.hloc_h5 import write_pairs
from night_pipeline.frames import read_frame
from night_pipeline.geometry import rotation_to_quaternion
from night_pipeline.mapping.features import (
    LocalFeatures,
    conf_name,
    extract,
    resolve_conf,
    save_features,
    to_colmap,
)
from night_pipeline.mapping.matching import match_features
from night_pipeline.mapping.triangulation import map_statistics, quiet_colmap
from night_pipeline.pairing.retrieval import global_descriptor, top_k

log = logging.getLogger(__name__)
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
PAIR_METHODS = ("exhaustive", "sequential", "retrieval")
POSE = ["x", "y", "z", "qw", "qx", "qy", "qz"]

# every setting of a reconstruction from photos, and its default
SFM_DEFAULTS: dict[str, Any] = {
    "features": "sift_hloc",  # a name of mapping.features.CONFS, or a dict with "base" and overrides
    "matcher": {"ratio": 0.8, "mutual": True},  # nearest neighbours, for confs naming no matcher
    # exhaustive: every pair; sequential: each image with the next `overlap` in name order (a
    # drive); retrieval: each image with its `num` most similar by global descriptor (hloc's
    # pairs_from_retrieval)
    "pairs": {"method": "exhaustive", "overlap": 5, "num": 10},
    # None: one SIMPLE_RADIAL camera of COLMAP's prior focal length (1.2 max(w, h)), refined;
    # a camera entry ({model, width, height, <params>}): that camera for every image
    "camera": None,
    "refine_intrinsics": None,  # None: refine only a camera that was not given
    "verification": {"max_error_px": 4.0, "min_inliers": 15},  # pycolmap's two-view geometry
    "mapper": {},  # pycolmap.IncrementalPipelineOptions (and .mapper) attributes, e.g. min_model_size
    "retrieval": {},  # mapping.pairing.retrieval.global_descriptor settings
    # None: positions are exact (truth): Umeyama's least squares; metres: they are noisy (GPS),
    # pycolmap's RANSAC over it with this inlier distance
    "align_max_error_m": None,
    "min_registered": 2,  # fewer registered images: the reconstruction failed (ValueError)
    "num_threads": 1,  # COLMAP's threads; 1 with a fixed seed: the same model every run
    "seed": 0,
    "name": "photos",  # what messages call the image set
    "verbose": False,  # COLMAP's own log
}


@dataclass(frozen=True)
class Similarity:
    """``x_target = scale * R @ x_source + t``."""

    scale: float
    rotation: np.ndarray
    translation: np.ndarray

    def apply(self, points: np.ndarray) -> np.ndarray:
        return self.scale * np.asarray(points, float) @ self.rotation.T + self.translation

    def to_pycolmap(self):
        import pycolmap

        return pycolmap.Sim3d(
            float(self.scale), pycolmap.Rotation3d(np.asarray(self.rotation, float)), self.translation
        )

    def to_dict(self) -> dict:
        return {
            "scale": float(self.scale),
            "rotation": np.asarray(self.rotation, float).tolist(),
            "translation": np.asarray(self.translation, float).tolist(),
        }


def umeyama(source: np.ndarray, target: np.ndarray) -> Similarity:
    """The least-squares similarity carrying ``source`` points ``(N, 3)`` onto ``target``
    (Umeyama 1991: the rotation from the SVD of their cross-covariance, a reflection excluded);
    needs three points not on one line."""
    src, dst = np.asarray(source, float).reshape(-1, 3), np.asarray(target, float).reshape(-1, 3)
    if len(src) != len(dst) or len(src) < 3:
        raise ValueError(f"umeyama: needs >= 3 point pairs, got {len(src)} and {len(dst)} points")
    mu_s, mu_d = src.mean(0), dst.mean(0)
    a, b = src - mu_s, dst - mu_d
    var_s = (a * a).sum() / len(src)
    U, S, Vt = np.linalg.svd(b.T @ a / len(src))
    if var_s <= 0 or S[1] <= 1e-12 * max(S[0], 1e-300):
        raise ValueError("umeyama: the source points lie on one line (or one point): no similarity")
    D = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[2, 2] = -1.0
    R = U @ D @ Vt
    scale = float(np.trace(np.diag(S) @ D) / var_s)
    return Similarity(scale, R, mu_d - scale * R @ mu_s)


def image_names(image_dir: str | os.PathLike) -> list[str]:
    """Every image under ``image_dir`` (by suffix), as paths relative to it with ``/``, sorted."""
    root = Path(image_dir)
    if not root.is_dir():
        raise ValueError(f"sfm_from_images: the image folder {root} does not exist")
    names = sorted(
        p.relative_to(root).as_posix()
        for p in root.rglob("*")
        if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES
    )
    if not names:
        raise ValueError(f"sfm_from_images: no image ({', '.join(IMAGE_SUFFIXES)}) under {root}")
    return names


def image_pairs(
    names: Sequence[str],
    method: str = "exhaustive",
    *,
    overlap: int = 5,
    num: int = 10,
    descriptors: np.ndarray | None = None,
) -> list[tuple[str, str]]:
    """Pairs ``(a, b)`` of ``names`` to match, each once, in a stable order: every pair
    (``exhaustive``), each image with the next ``overlap`` (``sequential``), or each with its
    ``num`` nearest by global ``descriptors`` (``retrieval``, rows in ``names``' order)."""
    checks.one_of("sfm_from_images.pairs.method", method, PAIR_METHODS)
    n = len(names)
    idx: set[tuple[int, int]] = set()
    if method == "exhaustive":
        idx = {(i, j) for i in range(n) for j in range(i + 1, n)}
    elif method == "sequential":
        overlap = checks.integer("sfm_from_images.pairs.overlap", overlap, 1)
        idx = {(i, j) for i in range(n) for j in range(i + 1, min(n, i + 1 + overlap))}
    else:
        num = checks.integer("sfm_from_images.pairs.num", num, 1)
        if descriptors is None or len(descriptors) != n:
            raise ValueError("sfm_from_images: retrieval pairs need one global descriptor per image")
        for i in range(n):
            others = np.delete(np.arange(n), i)
            found, _ = top_k(descriptors[i], descriptors[others], min(num, n - 1))
            idx.update((min(i, int(j)), max(i, int(j))) for j in others[found])
    return [(names[i], names[j]) for i, j in sorted(idx)]


def _camera_prior(entry: Mapping | None):
    """(model, params string) for COLMAP's image reader; ``None``: its default (SIMPLE_RADIAL,
    prior focal length 1.2 max(w, h))."""
    if entry is None:
        return "SIMPLE_RADIAL", ""
    from night_pipeline.formats.colmap_model import entry_params

    params = entry_params(entry, "sfm_from_images.camera")
    return str(entry.get("model", "PINHOLE")).upper(), ",".join(repr(p) for p in params)


def _mapper_options(c: dict):
    import pycolmap

    options = pycolmap.IncrementalPipelineOptions()
    options.num_threads = int(c["num_threads"])
    options.random_seed = int(c["seed"])
    options.mapper.random_seed = int(c["seed"])
    options.triangulation.random_seed = int(c["seed"])
    options.extract_colors = False
    refine = c["refine_intrinsics"]
    if refine is None:
        refine = c["camera"] is None
    options.ba_refine_focal_length = bool(refine)
    options.ba_refine_extra_params = bool(refine)
    options.mapper.abs_pose_refine_focal_length = bool(refine)
    options.mapper.abs_pose_refine_extra_params = bool(refine)
    for key, value in (c["mapper"] or {}).items():
        target = options.mapper if hasattr(options.mapper, key) and not hasattr(options, key) else options
        if not hasattr(target, key):
            raise ValueError(f"sfm_from_images.mapper: pycolmap has no incremental-mapping option {key!r}")
        setattr(target, key, value)
    return options


def _write_database(
    db_path: Path, image_dir: Path, names: list[str], keypoints: Mapping[str, np.ndarray], camera
) -> dict[str, int]:
    """Import the images (one camera for all, as hloc's ``CameraMode.SINGLE``) and their keypoints
    (COLMAP pixel coordinates); returns image name → id."""
    import pycolmap

    model, params = camera
    reader = pycolmap.ImageReaderOptions()
    reader.camera_model = model
    reader.camera_params = params
    pycolmap.Database.open(str(db_path)).close()  # an empty database with COLMAP's tables
    pycolmap.import_images(db_path, image_dir, pycolmap.CameraMode.SINGLE, names, reader)
    with pycolmap.Database.open(str(db_path)) as db:
        ids = {image.name: image.image_id for image in db.read_all_images()}
        missing = sorted(set(names) - set(ids))
        if missing:
            raise ValueError(f"sfm_from_images: COLMAP could not import {missing[:5]} from {image_dir}")
        for name in names:
            db.write_keypoints(ids[name], np.asarray(keypoints[name], np.float32).reshape(-1, 2))
    return ids


def _match(
    pairs: list[tuple[str, str]], features: Mapping[str, LocalFeatures], conf: dict, matcher: dict
) -> dict[tuple[str, str], np.ndarray]:
    """The raw matches of every pair (the configuration's own matcher, else nearest neighbours
    with ``matcher``'s settings)."""
    return {(a, b): match_features(features[a], features[b], conf, **matcher) for a, b in pairs}


def _write_matches(
    db_path: Path, ids: Mapping[str, int], matches: Mapping[tuple[str, str], np.ndarray]
) -> None:
    import pycolmap

    with pycolmap.Database.open(str(db_path)) as db:
        for (a, b), m in matches.items():
            db.write_matches(ids[a], ids[b], np.asarray(m, np.uint32).reshape(-1, 2))


def _verify(db_path: Path, pairs_path: Path, verification: dict, seed: int) -> int:
    """pycolmap's geometric verification of the matched pairs (hloc's ``estimation_and_geometric_
    verification``); returns the number of pairs that passed, with ``min_inliers`` inlier matches
    or more (COLMAP records the pairs that failed too, so its count of verified pairs is every pair)."""
    import pycolmap

    v = {**SFM_DEFAULTS["verification"], **(verification or {})}
    options = pycolmap.TwoViewGeometryOptions()
    options.min_num_inliers = int(v["min_inliers"])
    options.ransac.max_error = float(v["max_error_px"])
    options.ransac.max_num_trials = 20000  # hloc's
    options.ransac.min_inlier_ratio = 0.1  # hloc's
    options.ransac.random_seed = int(seed)
    pycolmap.verify_matches(db_path, pairs_path, options)
    with pycolmap.Database.open(str(db_path)) as db:
        _, inliers = db.read_two_view_geometry_num_inliers()
    return sum(int(n) >= options.min_num_inliers for n in inliers)


def _pose_row(image) -> list[float]:
    world_from_cam = image.cam_from_world().inverse()
    R_wc = np.asarray(world_from_cam.rotation.matrix(), float)
    return [*np.asarray(world_from_cam.translation, float).tolist(), *rotation_to_quaternion(R_wc).tolist()]


def _camera_entry(rec) -> dict:
    from night_pipeline.formats.colmap_model import camera_entry

    cameras = list(rec.cameras.values())
    return camera_entry(cameras[0])


def reconstruct(
    image_dir: str | os.PathLike,
    out: str | os.PathLike,
    names: Iterable[str] | None = None,
    positions: Mapping[str, Sequence[float]] | None = None,
    frame_ids: Mapping[str, str] | None = None,
    **conf: Any,
) -> dict:
    """Reconstruct the images ``names`` (paths relative to ``image_dir``; default: every image
    under it) into the map folder ``out`` (see the module's docstring) and return its statistics.

    ``positions``: known camera centres by name (metres: GPS in a local frame, or truth;
    :func:`frame_positions` of a frame table). With three or more of them registered, the model
    is carried onto them by :func:`align` (Umeyama by least squares, or RANSAC with
    ``align_max_error_m``) before it is written, and the statistics hold the aligned camera errors;
    without, it is written as reconstructed, ``scale_free``. ``conf``: the keys of
    :data:`SFM_DEFAULTS`. ``frame_ids``: the name each image takes in the map (its model,
    ``frames.parquet`` and the statistics), e.g. a frame table's ``frame_id`` by ``path``; default
    its path. Raises ``ValueError`` naming the image set when fewer than ``min_registered`` images
    register.
    """
    import pycolmap

    c = checks.with_defaults(SFM_DEFAULTS, conf, "sfm_from_images")
    started = time.perf_counter()
    image_dir, out = Path(image_dir), Path(out)
    names = sorted(names) if names is not None else image_names(image_dir)
    rename = {n: str((frame_ids or {}).get(n, n)) for n in names}
    if len(set(rename.values())) != len(rename):
        raise ValueError(f"sfm_from_images: {c['name']}: frame_ids give two images the same name")
    if len(names) < 2:
        raise ValueError(f"sfm_from_images: {c['name']} has {len(names)} image(s); SfM needs at least 2")
    feature_conf = resolve_conf(c["features"])
    matcher = {**SFM_DEFAULTS["matcher"], **(c["matcher"] or {})}
    pair_conf = {**SFM_DEFAULTS["pairs"], **(c["pairs"] or {})}
    retrieval = dict(c["retrieval"] or {})

    features: dict[str, LocalFeatures] = {}
    descriptors = []
    for name in names:
        image = read_frame(image_dir / name)
        features[name] = extract(image, feature_conf)
        descriptors.append(global_descriptor(image, **retrieval))
    descriptors = np.stack(descriptors).astype(np.float32)
    pairs = image_pairs(
        names,
        pair_conf["method"],
        overlap=pair_conf["overlap"],
        num=pair_conf["num"],
        descriptors=descriptors,
    )

    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=".sfm.", dir=out) as tmp_name:
        tmp = Path(tmp_name)
        db_path, pairs_path = tmp / "database.db", tmp / "pairs.txt"
        write_pairs(pairs_path, pairs)  # COLMAP reads hloc's pairs format: names by image path
        keypoints = {n: to_colmap(f.points) for n, f in features.items()}
        with quiet_colmap(c["verbose"]):
            ids = _write_database(db_path, image_dir, names, keypoints, _camera_prior(c["camera"]))
            matches = _match(pairs, features, feature_conf, matcher)
            _write_matches(db_path, ids, matches)
            n_matches = sum(len(m) for m in matches.values())
            verified = _verify(db_path, pairs_path, c["verification"], c["seed"])
            (tmp / "models").mkdir()
            models = pycolmap.incremental_mapping(db_path, image_dir, tmp / "models", _mapper_options(c))
        if not models:
            rec = None
        else:
            rec = max(models.values(), key=lambda r: (r.num_reg_images(), r.num_points3D()))
        registered = 0 if rec is None else int(rec.num_reg_images())
        if registered < int(c["min_registered"]):
            raise TooFewRegistered(
                f"sfm_from_images: {c['name']}: {registered} of {len(names)} images registered "
                f"(min_registered={c['min_registered']}); {verified} of {len(pairs)} pairs passed "
                f"geometric verification with {n_matches} raw matches — more overlap between the "
                "photos, more pairs (sfm_from_images.pairs) or other features"
            )
        reg_names = sorted(image.name for image in rec.images.values() if image.has_pose)
        stats = {
            "name": c["name"],
            "images": len(names),
            "unregistered": sorted(rename[n] for n in set(names) - set(reg_names)),
            "models": len(models),
            "pairs": len(pairs),
            "pairs_verified": verified,
            "raw_matches": int(n_matches),
            "features": conf_name(c["features"]),
            "mean_keypoints": float(np.mean([len(f) for f in features.values()])),
            **map_statistics(rec),
        }
        alignment = None
        if positions is not None:
            known = [n for n in reg_names if n in positions and np.isfinite(positions[n]).all()]
            stats["aligned_to"] = len(known)
            alignment = align(rec, positions, max_error_m=c["align_max_error_m"])
            if alignment is not None:
                rec.transform(alignment.to_pycolmap())
                errors = camera_errors(rec, positions)
                stats["aligned_median_error_m"] = float(errors["error_m"].median())
                stats["aligned_max_error_m"] = float(errors["error_m"].max())
        _write_map_folder(out, rec, features, dict(zip(names, descriptors, strict=True)), rename=rename)
        for image in rec.images.values():  # the map's names (database.db keeps the paths)
            image.name = rename.get(image.name, image.name)
        (out / "model").mkdir(exist_ok=True)
        rec.write_binary(str(out / "model"))
        shutil.copyfile(db_path, out / "database.db")
        named = [(rename[a], rename[b]) for a, b in pairs]  # by the map's names, as sfm_map's
        if any(c.isspace() for pair in named for name in pair for c in name):
            log.warning("sfm_from_images: frame ids with whitespace: the map's pairs.txt is not written")
            (out / "pairs.txt").unlink(missing_ok=True)  # nor an older map's left standing
        else:
            write_pairs(out / "pairs.txt", named)

    info = {
        "camera": _camera_entry(rec),
        "features": feature_conf,
        "features_name": conf_name(c["features"]),
        "matcher": matcher,
        "pairs": pair_conf,
        "retrieval": retrieval,
        "source": "sfm_from_images",
        "scale_free": alignment is None,
        "alignment": alignment.to_dict() if alignment is not None else None,
        "statistics": stats,
    }
    (out / "map.json").write_text(json.dumps(info, indent=1, sort_keys=True))
    return {**stats, "seconds": round(time.perf_counter() - started, 2)}


def _image_id(rec, name: str) -> int:
    image = rec.find_image_with_name(name)
    if image is None:
        raise KeyError(name)
    return image.image_id


def _write_map_folder(
    out: Path,
    rec,
    features: Mapping[str, LocalFeatures],
    descriptors: Mapping[str, np.ndarray],
    *,
    rename: Mapping[str, str],
) -> None:
    """The registered images' features, pose table (``frame_id``: ``rename`` of the image name)
    and global descriptors (by image name) in the layout of :mod:`night_pipeline.mapping.sfm_map`."""
    reg_names = sorted(image.name for image in rec.images.values() if image.has_pose)
    rows = []
    for i, name in enumerate(reg_names):
        file = f"{i:06d}.npz"
        save_features(out / "features" / file, features[name])
        image = rec.images[_image_id(rec, name)]
        rows.append([rename[name], file, *_pose_row(image), len(features[name])])
    table = pd.DataFrame(rows, columns=["frame_id", "features_file", *POSE, "keypoints"])
    table.to_parquet(out / "frames.parquet", index=False)
    np.save(out / "retrieval.npy", np.stack([descriptors[n] for n in reg_names]))


def frame_positions(frames: pd.DataFrame) -> tuple[dict[str, np.ndarray], str]:
    """Known camera positions of a frame table by its ``path``, and where they come from:
    the pose columns' centres of the frames that have a pose (``"poses"``: the truth or a
    reference model; at least three frames, and a frame without one has no position); else the
    valid GPS fixes (``gps_valid``) as east, north and altitude metres about their mean fix
    (``"gps"``, noisy: align with ``align_max_error_m``); else none (``"none"``)."""
    from night_pipeline.geometry import geodetic_to_enu

    paths = frames["path"].astype(str).to_numpy()
    if all(c in frames.columns for c in POSE):
        values = frames[POSE].apply(pd.to_numeric, errors="coerce").to_numpy(float)
        posed = np.isfinite(values).all(axis=1)
        if posed.sum() >= 3:
            return dict(zip(paths[posed], values[posed, :3], strict=True)), "poses"
    if "gps_valid" in frames.columns:
        valid = frames["gps_valid"].fillna(False).astype(bool).to_numpy()
        if valid.sum() >= 3:
            lat, lon = (frames[c].to_numpy(float)[valid] for c in ("latitude", "longitude"))
            east, north = geodetic_to_enu(lat, lon, float(lat.mean()), float(lon.mean()))
            alt = frames["altitude"].to_numpy(float)[valid] if "altitude" in frames.columns else None
            up = np.zeros(len(lat)) if alt is None or not np.isfinite(alt).all() else alt - alt.mean()
            return dict(zip(paths[valid], np.stack([east, north, up], axis=1), strict=True)), "gps"
    return {}, "none"


class TooFewRegistered(ValueError):
    """A reconstruction registered fewer than ``min_registered`` images (the photos cannot make
    a map with these settings)."""


def positions_said(source: str, known: int, frames: int, name: str = "the frames") -> str:
    """How a map from images is placed, in words (the stage plan's and the map report's):
    ``SfM from images (aligned to ...)`` or ``SfM from images (scale-free: ...)``."""
    if source == "poses":
        return f"SfM from images (aligned to the camera poses of {known} of {frames} frames)"
    if source == "gps":
        return f"SfM from images (aligned to the GPS fixes of {known} of {frames} frames)"
    return f"SfM from images (scale-free: no camera pose or GPS fix on {name})"


def reconstruct_maps(
    frames: pd.DataFrame,
    root: str | os.PathLike,
    out: str | os.PathLike,
    features: str | list | dict,
    camera: Mapping | None = None,
    **conf: Any,
) -> dict[str, dict]:
    """The maps of a frame table without (all its) poses, one per feature configuration of
    ``features`` (``mapping.sfm_map.feature_confs``), as :func:`mapping.sfm_map.build_maps` makes
    them from known poses: each reconstructed by :func:`reconstruct` into ``out/<name>`` from the
    frames' images (``path`` relative to ``root``), its images named by ``frame_id``, then the
    maps' index — so the folder loads as ``SfMMaps``.

    Each map is carried onto the frames' known positions (:func:`frame_positions`): their poses
    where three or more frames have one (least squares), else their GPS fixes (RANSAC with
    ``align_max_error_m``, east/north/up metres about the mean fix), else it stays scale-free.
    ``camera``: one camera entry for every frame (kept as given unless ``refine_intrinsics``);
    ``conf``: the other keys of :data:`SFM_DEFAULTS`. Returns each map's statistics by name, with
    ``method``, ``placed`` (:func:`positions_said`), ``positions`` (the source) and
    ``registered_share``. Raises :class:`TooFewRegistered` when a map registers fewer than
    ``min_registered`` frames.
    """
    from night_pipeline.mapping.sfm_map import MAPS_INDEX, feature_confs

    out = Path(out)
    confs = feature_confs(features)
    frames = frames.sort_values("frame_id").reset_index(drop=True)
    paths = frames["path"].astype(str).tolist()
    positions, source = frame_positions(frames)
    label = str(conf.pop("name", "map"))
    options = {**conf, "camera": camera}
    if source != "gps":
        options["align_max_error_m"] = None  # poses are exact: least squares
    placed = positions_said(source, len(positions), len(frames), repr(label))
    reports = {}
    for name, feature_conf in confs.items():
        stats = reconstruct(
            root,
            out / name,
            paths,
            positions=positions or None,
            frame_ids=dict(zip(paths, frames["frame_id"].astype(str), strict=True)),
            **{**options, "features": feature_conf, "name": f"{label} ({name})"},
        )
        reports[name] = {
            "method": "sfm_from_images",
            "placed": placed,
            "positions": source,
            "registered_share": stats["registered_frames"] / stats["images"],
            **stats,
        }
    (out / MAPS_INDEX).write_text(json.dumps({"maps": list(confs), "method": "sfm_from_images"}, indent=1))
    return reports


def camera_errors(rec, positions: Mapping[str, Sequence[float]]) -> pd.DataFrame:
    """``name, error_m`` of every registered image with a known position: the distance of its
    camera centre in ``rec`` (aligned beforehand) from that position."""
    rows = []
    for image in rec.images.values():
        if image.has_pose and image.name in positions:
            p = np.asarray(positions[image.name], float)
            if np.isfinite(p).all():
                rows.append((image.name, float(np.linalg.norm(image.projection_center() - p))))
    return pd.DataFrame(rows, columns=["name", "error_m"]).sort_values("name", ignore_index=True)


def align(
    rec, positions: Mapping[str, Sequence[float]], max_error_m: float | None = None, min_common: int = 3
) -> Similarity | None:
    """The similarity carrying ``rec``'s camera centres onto ``positions`` (by name): Umeyama's
    least squares over every registered image with a position, or, with ``max_error_m``,
    pycolmap's LO-RANSAC over it (``align_reconstruction_to_locations``: fixes farther than that
    from their aligned camera are outliers, as GPS fixes may be). ``None`` when fewer than
    ``min_common`` images have positions or RANSAC finds none. ``rec`` is left as it is."""
    import pycolmap

    known = [
        image
        for image in rec.images.values()
        if image.has_pose and image.name in positions and np.isfinite(positions[image.name]).all()
    ]
    if len(known) < max(3, int(min_common)):
        return None
    source = np.array([image.projection_center() for image in known])
    target = np.array([positions[image.name] for image in known], float)
    if max_error_m is None:
        return umeyama(source, target)
    options = pycolmap.RANSACOptions()
    options.max_error = float(max_error_m)
    options.random_seed = 0
    sim = pycolmap.align_reconstruction_to_locations(
        rec, [image.name for image in known], target, int(min_common), options
    )
    if sim is None:
        return None
    return Similarity(
        float(sim.scale), np.asarray(sim.rotation.matrix(), float), np.asarray(sim.translation, float)
    )


REGISTER_DEFAULTS: dict[str, Any] = {"k": None, "match": {}, "pose": {}}


def register_queries(
    sfm_dir: str | os.PathLike,
    queries: Mapping[str, str | os.PathLike],
    cameras: Mapping[str, Mapping] | None = None,
    **options: Any,
) -> pd.DataFrame:
    """Register each query image (name → path) against the map folder ``sfm_dir``: its features
    (the map's configuration) matched to those of its ``k`` most similar map images by global
    descriptor (``None``: every map image), the 2-D–3-D matches through them, and the absolute pose
    from pycolmap's LO-RANSAC and refinement in the query's own camera — ``cameras[name]``
    (a camera entry, any COLMAP model, as a query list gives it), else a SIMPLE_RADIAL camera of
    COLMAP's prior focal length whose focal length and distortion are refined with the pose.

    One row per query: ``name, status`` (``registered`` | ``refused``), ``reason`` (the
    ``mapping.localize`` failure reason when refused: too few 2-D–3-D matches, no pose, too few
    inliers), ``matches_2d3d``, ``inliers``, the pose (camera centre, ``R_wc`` quaternion) and
    the camera's focal length after refinement. ``options``: the keys of :data:`REGISTER_DEFAULTS`
    (``match`` and ``pose``: those of ``mapping.localize``'s ``MATCH_DEFAULTS`` and ``POSE_DEFAULTS``).
    """
    import pycolmap

    from night_pipeline.formats.colmap_model import colmap_camera
    from night_pipeline.mapping.localize import (
        NO_POSE,
        POSE_DEFAULTS,
        TOO_FEW_INLIERS,
        TOO_FEW_MATCHES,
        matches_2d3d,
    )
    from night_pipeline.mapping.sfm_map import SfMMap

    sfm = SfMMap(sfm_dir)
    o = checks.with_defaults(REGISTER_DEFAULTS, options, "sfm_from_images.register")
    k, match = o["k"], o["match"]
    p = checks.with_defaults(POSE_DEFAULTS, o["pose"], "sfm_from_images.register.pose")
    map_frames = sfm.frames["frame_id"].astype(str).tolist()
    rows = []
    for name, path in queries.items():
        image = read_frame(path)
        h, w = image.shape[:2]
        feats = extract(image, sfm.info["features"])
        frames = map_frames
        if k is not None:
            idx, _ = top_k(
                global_descriptor(image, **sfm.info["retrieval"]), sfm.retrieval_descriptors, int(k)
            )
            frames = [map_frames[i] for i in idx]
        p2d, p3d = matches_2d3d(feats, sfm, frames, **dict(match or {}))
        entry = (cameras or {}).get(name)
        refine = entry is None
        if entry is None:
            f = 1.2 * max(w, h)
            entry = {
                "model": "SIMPLE_RADIAL",
                "width": w,
                "height": h,
                "f": f,
                "cx": w / 2,
                "cy": h / 2,
                "k": 0.0,
            }
        camera = colmap_camera(entry, where=f"query {name}")
        row = {
            "name": name,
            "status": "refused",
            "reason": "",
            "matches_2d3d": len(p2d),
            "inliers": 0,
            **dict.fromkeys(POSE, float("nan")),
            "focal_px": float("nan"),
        }
        if len(p2d) < max(4, int(p["min_matches"])):
            row["reason"] = TOO_FEW_MATCHES
            rows.append(row)
            continue
        estimation = pycolmap.AbsolutePoseEstimationOptions()
        estimation.ransac.max_error = float(p["max_error_px"])
        estimation.ransac.random_seed = 0
        estimation.estimate_focal_length = refine
        refinement = pycolmap.AbsolutePoseRefinementOptions()
        refinement.refine_focal_length = refine
        refinement.refine_extra_params = refine
        ret = pycolmap.estimate_and_refine_absolute_pose(
            np.ascontiguousarray(p2d, np.float64),
            np.ascontiguousarray(p3d, np.float64),
            camera,
            estimation,
            refinement,
        )
        if ret is None:
            row["reason"] = NO_POSE
        elif int(ret["num_inliers"]) < int(p["min_inliers"]):
            row.update(reason=TOO_FEW_INLIERS, inliers=int(ret["num_inliers"]))
        else:
            world_from_cam = ret["cam_from_world"].inverse()
            R_wc = np.asarray(world_from_cam.rotation.matrix(), float)
            values = [*np.asarray(world_from_cam.translation, float), *rotation_to_quaternion(R_wc)]
            row.update(
                status="registered",
                inliers=int(ret["num_inliers"]),
                focal_px=float(camera.mean_focal_length()),
            )
            row.update(dict(zip(POSE, (float(v) for v in values), strict=True)))
        rows.append(row)
    return pd.DataFrame(rows)


def _parse_camera(text: str | None) -> dict | None:
    if not text:
        return None
    from night_pipeline.formats.colmap_model import parameter_names

    model, width, height, *params = text.split()
    names = parameter_names(model)
    if len(params) != len(names):
        raise SystemExit(f"--camera: {model} takes {len(names)} parameters ({', '.join(names)})")
    return {
        "model": model.upper(),
        "width": int(width),
        "height": int(height),
        **dict(zip(names, map(float, params), strict=True)),
    }


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m night_pipeline.mapping.sfm_from_images",
        description="A map from photos alone (pycolmap incremental mapping), as hloc's reconstruction.",
    )
    parser.add_argument("images", type=Path, help="folder of photos (searched recursively)")
    parser.add_argument("out", type=Path, help="map folder to write")
    parser.add_argument("--features", default=SFM_DEFAULTS["features"], help="a mapping.features.CONFS name")
    parser.add_argument("--pairs", default="exhaustive", choices=PAIR_METHODS)
    parser.add_argument("--overlap", type=int, default=5, help="sequential pairs: the next N images")
    parser.add_argument("--num", type=int, default=10, help="retrieval pairs: the N most similar")
    parser.add_argument("--camera", help='one camera for all photos: "MODEL width height params..."')
    parser.add_argument("--min-model-size", type=int, default=3, help="smallest model kept (images)")
    parser.add_argument(
        "--queries",
        nargs="*",
        default=[],
        help="images (relative to the folder) kept out of the map and registered against it",
    )
    args = parser.parse_args(argv)
    queries = set(args.queries)
    names = [n for n in image_names(args.images) if n not in queries]
    stats = reconstruct(
        args.images,
        args.out,
        names,
        features=args.features,
        pairs={"method": args.pairs, "overlap": args.overlap, "num": args.num},
        camera=_parse_camera(args.camera),
        mapper={"min_model_size": args.min_model_size},
        name=str(args.images),
    )
    print(json.dumps(stats, indent=1))
    if queries:
        table = register_queries(args.out, {q: args.images / q for q in sorted(queries)})
        table.to_csv(args.out / "queries.csv", index=False)
        print(table.to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
