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
    descriptors ``(N, D)``; hloc's float16 read as float32, other types kept)."""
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
            out[name] = LocalFeatures(points, np.ascontiguousarray(desc))
    return out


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
