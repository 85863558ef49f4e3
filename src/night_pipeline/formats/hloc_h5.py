"""hloc's feature and match files, so that hloc and the project can read each other's work.

``features.h5`` (hloc's ``extract_features.py``): one group per image name (a name with ``/``
is a nested group, as ``h5py.create_group`` makes it), holding

* ``keypoints`` ``(N, 2)`` float, in hloc's pixel convention: the *centre* of the top-left
  pixel is (0, 0), the project's (OpenCV's) too; hloc adds 0.5 when it hands them to COLMAP
  (``triangulation.py``, ``localize_sfm.py``), as :func:`~night_pipeline.mapping.features.to_colmap`
  does. Its attribute ``uncertainty`` (pixels; 1 at full resolution) scales hloc's epipolar
  threshold.
* ``descriptors`` ``(D, N)``: hloc stores one descriptor per *column*;
* ``scores`` ``(N,)`` (zeros where the detector gives none, as hloc's SIFT does);
* ``image_size`` ``[width, height]`` of the image the keypoints are in.

``matches.h5`` (``match_features.py``): one group per pair named by :func:`names_to_pair`
(each name's ``/`` replaced by ``-``, then the two joined by ``/``), holding ``matches0``
``(N0,)``, the index in image 1 of each keypoint of image 0 or -1, and ``matching_scores0``.
hloc writes them as int16 and float16; here int32 and float32, which hloc's readers take the
same and which cannot overflow past 32,767 keypoints. ``pairs-*.txt``: ``name0 name1`` a line.

Files are written whole under a temporary name and renamed into place.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from functools import lru_cache
from pathlib import Path

import numpy as np

from night_pipeline.atomic import temporary_beside, write_bytes
from night_pipeline.mapping.features import LocalFeatures


def names_to_pair(name0: str, name1: str, separator: str = "/") -> str:
    """hloc's key of a pair in ``matches.h5``."""
    return separator.join((name0.replace("/", "-"), name1.replace("/", "-")))


def _write_h5(path: str | os.PathLike, fill) -> None:
    import h5py

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = temporary_beside(path)
    os.close(fd)
    try:
        with h5py.File(tmp, "w", libver="latest") as f:
            fill(f)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_features(
    path: str | os.PathLike,
    features: Mapping[str, LocalFeatures],
    image_sizes: Mapping[str, tuple[int, int]],
    scores: Mapping[str, np.ndarray] | None = None,
) -> None:
    """Write the features of each image name (``image_sizes``: its ``(width, height)``) as hloc's
    ``features.h5``."""
    missing = sorted(set(features) - set(image_sizes))
    if missing:
        raise ValueError(f"features file {path}: no image size for {missing[:5]}")

    def fill(f) -> None:
        for name, feats in features.items():
            n = len(feats.points)
            s = np.zeros(n, np.float32) if scores is None or name not in scores else scores[name]
            if len(s) != n or len(feats.descriptors) != n:
                raise ValueError(
                    f"features file {path}: {name} has {n} keypoints, {len(feats.descriptors)} "
                    f"descriptors and {len(s)} scores"
                )
            group = f.create_group(name)
            group.create_dataset("keypoints", data=np.asarray(feats.points, np.float32).reshape(-1, 2))
            group["keypoints"].attrs["uncertainty"] = 1.0
            group.create_dataset("descriptors", data=np.ascontiguousarray(np.asarray(feats.descriptors).T))
            group.create_dataset("scores", data=np.asarray(s, np.float32))
            group.create_dataset("image_size", data=np.asarray(image_sizes[name], np.int64))

    _write_h5(path, fill)


def feature_names(path: str | os.PathLike) -> list[str]:
    """The image names of a ``features.h5``, sorted (the groups that hold ``keypoints``)."""
    import h5py

    names = []

    def visit(key: str, obj) -> None:
        if isinstance(obj, h5py.Dataset) and key.rsplit("/", 1)[-1] == "keypoints":
            names.append(obj.parent.name.strip("/"))

    with h5py.File(str(path), "r", libver="latest") as f:
        f.visititems(visit)
    return sorted(names)


def read_features(path: str | os.PathLike, names: Iterable[str] | None = None) -> dict[str, LocalFeatures]:
    """The features of ``names`` (default: every image) from an hloc ``features.h5``, as the
    project's :class:`LocalFeatures` (keypoints float32 in the same pixel convention,
    descriptors ``(N, D)``; hloc's float16 read as float32, other types kept; the image's size
    where the file has it)."""
    import h5py

    names = feature_names(path) if names is None else list(names)
    out = {}
    with h5py.File(str(path), "r", libver="latest") as f:
        for name in names:
            if name not in f or "keypoints" not in f[name]:
                raise ValueError(f"features file {path}: no keypoints for image {name!r}")
            if "descriptors" not in f[name]:
                raise ValueError(f"features file {path}: image {name!r} has keypoints but no descriptors")
            points = np.asarray(f[name]["keypoints"], np.float32)
            desc = np.asarray(f[name]["descriptors"]).T
            if desc.dtype == np.float16:
                desc = desc.astype(np.float32)
            if len(desc) != len(points):
                raise ValueError(
                    f"features file {path}: image {name!r} has {len(points)} keypoints and descriptors "
                    f"of shape {f[name]['descriptors'].shape} (hloc's is (D, N))"
                )
            size = tuple(int(v) for v in f[name]["image_size"]) if "image_size" in f[name] else (0, 0)
            out[name] = LocalFeatures(points, np.ascontiguousarray(desc), size)
    return out


@lru_cache(maxsize=8)
def _names_by_suffix(path: str, version: int) -> dict[str, str]:
    """Every image name of a ``features.h5`` keyed by itself and by each of its trailing path
    parts (``db/1.jpg``: also ``1.jpg``); a part two names share maps to neither."""
    index: dict[str, str] = {}
    shared: set[str] = set()
    for name in feature_names(path):
        parts = name.split("/")
        for i in range(len(parts)):
            key = "/".join(parts[i:])
            if key in index and index[key] != name:
                shared.add(key)
            index[key] = name
    return {k: v for k, v in index.items() if k not in shared}


def image_name(path: str | os.PathLike, image: str | os.PathLike) -> str:
    """The name in the ``features.h5`` at ``path`` of the image at ``image`` (a path, absolute or
    relative): the longest trailing part of it that the file holds (hloc names images relative
    to the folder it extracted from). Raises ``ValueError`` naming both when none is."""
    index = _names_by_suffix(str(path), Path(path).stat().st_mtime_ns)
    parts = Path(image).as_posix().split("/")
    for i in range(len(parts)):
        key = "/".join(parts[i:])
        if key in index:
            return index[key]
    raise ValueError(f"features file {path}: no image whose name {Path(image).as_posix()!r} ends with")


def features_of_image(
    path: str | os.PathLike, image: str | os.PathLike, size: tuple[int, int] | None = None
) -> LocalFeatures:
    """The features of the image at ``image`` (:func:`image_name`) from the ``features.h5`` at
    ``path``, with the image's ``size``; a file whose ``image_size`` is another is refused (its
    keypoints would lie elsewhere)."""
    name = image_name(path, image)
    feats = read_features(path, [name])[name]
    stored = feats.image_size if feats.image_size != (0, 0) else None
    if size is not None and stored is not None and stored != tuple(size):
        raise ValueError(
            f"features file {path}: {name} was extracted from a {stored[0]}x{stored[1]} image, "
            f"this one is {size[0]}x{size[1]}"
        )
    return LocalFeatures(feats.points, feats.descriptors, tuple(size or stored or (0, 0)))


def write_matches(
    path: str | os.PathLike,
    matches: Mapping[tuple[str, str], np.ndarray],
    n_keypoints: Mapping[str, int],
    scores: Mapping[tuple[str, str], np.ndarray] | None = None,
) -> None:
    """Write matches (``{(name0, name1): (M, 2) keypoint indices}``) as hloc's ``matches.h5``;
    ``n_keypoints``: each image's keypoint count; ``scores``: ``(M,)`` per pair (default 1)."""

    def fill(f) -> None:
        for (name0, name1), pair_matches in matches.items():
            m = np.asarray(pair_matches, np.int64).reshape(-1, 2)
            n0, n1 = int(n_keypoints[name0]), int(n_keypoints[name1])
            where = f"matches file {path}: pair ({name0}, {name1})"
            if len(m) and (m.min() < 0 or m[:, 0].max() >= n0 or m[:, 1].max() >= n1):
                raise ValueError(f"{where}: an index outside the {n0} and {n1} keypoints")
            if len(np.unique(m[:, 0])) != len(m):
                raise ValueError(f"{where}: a keypoint of {name0} is matched twice (matches0 holds one)")
            s = np.ones(len(m)) if scores is None else np.asarray(scores[(name0, name1)], float)
            matches0 = np.full(n0, -1, np.int32)
            matches0[m[:, 0]] = m[:, 1]
            scores0 = np.zeros(n0, np.float32)
            scores0[m[:, 0]] = s
            group = f.create_group(names_to_pair(name0, name1))
            group.create_dataset("matches0", data=matches0)
            group.create_dataset("matching_scores0", data=scores0)

    _write_h5(path, fill)


def read_matches(path: str | os.PathLike, name0: str, name1: str) -> tuple[np.ndarray, np.ndarray]:
    """``(M, 2)`` keypoint indices of ``name0`` and ``name1`` and their scores from an hloc
    ``matches.h5``, whichever order the pair was stored in (hloc's ``get_matches``)."""
    import h5py

    with h5py.File(str(path), "r", libver="latest") as f:
        key, reverse = names_to_pair(name0, name1), False
        if key not in f:
            key, reverse = names_to_pair(name1, name0), True
        if key not in f:
            raise ValueError(f"matches file {path}: no pair ({name0}, {name1}) in either order")
        matches0 = np.asarray(f[key]["matches0"])
        scores0 = np.asarray(f[key]["matching_scores0"], np.float32)
    idx = np.flatnonzero(matches0 != -1)
    m = np.stack([idx, matches0[idx]], -1).astype(np.int64)
    return (m[:, ::-1].copy() if reverse else m), scores0[idx]


def write_pairs(path: str | os.PathLike, pairs: Iterable[tuple[str, str]]) -> None:
    """hloc's ``pairs-*.txt``: ``name0 name1`` a line."""
    lines = []
    for name0, name1 in pairs:
        if any(c.isspace() for c in name0 + name1):
            raise ValueError(
                f"pairs file {path}: names with whitespace cannot be written ({name0!r}, {name1!r})"
            )
        lines.append(f"{name0} {name1}\n")
    write_bytes(Path(path), "".join(lines).encode())


def read_pairs(path: str | os.PathLike) -> list[tuple[str, str]]:
    """The pairs of an hloc ``pairs-*.txt``, in its order; a line without two names is named."""
    pairs = []
    for lineno, line in enumerate(Path(path).read_text().splitlines(), start=1):
        fields = line.split()
        if not fields or fields[0].startswith("#"):
            continue
        if len(fields) != 2:
            raise ValueError(f"{path}:{lineno}: expected 'name0 name1', got {line.strip()!r}")
        pairs.append((fields[0], fields[1]))
    return pairs


def export_map(map_dir: str | os.PathLike, out: str | os.PathLike) -> dict:
    """A map folder's inputs as hloc's files under ``out``: ``features.h5`` (every map frame's
    keypoints and descriptors, named as the map's COLMAP model names its images: by frame id),
    ``pairs-db.txt`` and ``matches.h5`` (the pairs and their epipolar-verified matches) — with the
    map's ``model/``, what hloc's ``triangulation.py`` reads. Returns what it wrote (counts)."""
    import shutil

    from night_pipeline.mapping.sfm_map import SfMMap

    sfm, out = SfMMap(map_dir), Path(out)
    missing = [f for f in ("pairs.txt", "matches.h5") if not (sfm.path / f).is_file()]
    if missing:
        raise ValueError(
            f"{sfm.path}: no {missing} (a map built before they were written, or one from photos "
            "alone, whose matches are in its database.db)"
        )
    ids = sfm.frames["frame_id"].astype(str).tolist()
    features = {fid: sfm.features(fid) for fid in ids}
    write_features(out / "features.h5", features, {fid: f.image_size for fid, f in features.items()})
    out.mkdir(parents=True, exist_ok=True)
    for src, dst in (("pairs.txt", "pairs-db.txt"), ("matches.h5", "matches.h5")):
        shutil.copyfile(sfm.path / src, out / dst)
    return {"images": len(ids), "pairs": len(read_pairs(out / "pairs-db.txt"))}


def export_queries(
    map_dir: str | os.PathLike, images: Mapping[str, str | os.PathLike], out: str | os.PathLike, k: int = 20
) -> dict:
    """Query images' inputs for hloc's ``localize_sfm.py`` under ``out``, beside :func:`export_map`'s
    files: each image's features with the map's own configuration (added to ``features.h5`` under
    its name), its ``k`` map frames of most similar global descriptor (``pairs-query.txt``, the
    map's own retrieval) and their matches with the map's matcher (``matches-query.h5``): the
    2-D–3-D matches :func:`~night_pipeline.mapping.localize.matches_2d3d` forms from them.
    ``images``: name → image path. Returns what it wrote (counts)."""
    from night_pipeline.frames import read_frame
    from night_pipeline.mapping.features import extract
    from night_pipeline.mapping.localize import MATCH_DEFAULTS, retrieve
    from night_pipeline.mapping.matching import match_features
    from night_pipeline.mapping.sfm_map import SfMMap
    from night_pipeline.pairing.retrieval import global_descriptor

    sfm, out = SfMMap(map_dir), Path(out)
    if not (out / "features.h5").is_file():
        raise ValueError(f"{out}: no features.h5 of the map: run export_map first")
    features = read_features(out / "features.h5")
    clash = sorted(set(images) & set(features))
    if clash:
        raise ValueError(f"{out}/features.h5: query names {clash[:5]} are map images' names already")
    pairs, matches = [], {}
    for name, path in images.items():
        image = read_frame(path)
        features[name] = extract(image, sfm.info["features"], name=path)
        for fid in retrieve(sfm, global_descriptor(image, **sfm.info["retrieval"]), k):
            pairs.append((name, fid))
            matches[(name, fid)] = match_features(
                features[name], features[fid], sfm.info["features"], **MATCH_DEFAULTS
            )
    write_features(out / "features.h5", features, {n: f.image_size for n, f in features.items()})
    write_pairs(out / "pairs-query.txt", pairs)
    write_matches(out / "matches-query.h5", matches, {n: len(f.points) for n, f in features.items()})
    return {"queries": len(images), "pairs": len(pairs)}


def main(argv: Iterable[str] | None = None) -> int:
    """``python -m night_pipeline.formats.hloc_h5 <map folder> <out> [--queries <image> ...]
    [--k 20]``: :func:`export_map`, then :func:`export_queries` of the images given (each named
    by its file name)."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m night_pipeline.formats.hloc_h5")
    parser.add_argument("map_dir", type=Path, help="a map folder (06_models/day_maps/<features>)")
    parser.add_argument("out", type=Path, help="where to write features.h5, pairs-db.txt, matches.h5")
    parser.add_argument("--queries", type=Path, nargs="*", default=[], help="query images to add")
    parser.add_argument("--k", type=int, default=20, help="map frames retrieved per query")
    args = parser.parse_args(None if argv is None else list(argv))
    said = export_map(args.map_dir, args.out)
    print(f"{args.out}: features of {said['images']} images, {said['pairs']} pairs, their matches")
    if args.queries:
        said = export_queries(args.map_dir, {q.name: q for q in args.queries}, args.out, args.k)
        print(f"{args.out}: {said['queries']} queries, {said['pairs']} query pairs, their matches")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
