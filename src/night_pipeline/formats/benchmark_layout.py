"""The benchmarks' dataset layouts, as their authors publish them and hloc's pipelines read them,
into the raw layout's tables (``traversals.csv``, one ``metadata.csv`` per traversal,
``cameras.json``), without copying or converting a file.

**Aachen Day-Night v1.1** (hloc's ``pipelines/Aachen_v1_1``)::

    images/images_upright/db/<name>.jpg                      database (day) images
    images/images_upright/query/night/nexus5x.../<name>.jpg  query images
    3D-models/aachen_v_1_1/{cameras,images,points3D}.bin     the reference model (COLMAP)
    3D-models/aachen_v_1_1/database_intrinsics_v1_1.txt      database intrinsics (optional here)
    queries/night_time_queries_with_intrinsics.txt           query list with intrinsics
    queries/day_time_queries_with_intrinsics.txt

Image names in the model and the lists are relative to ``images/images_upright``; the submission
names a query by its file name alone (hloc's ``localize_sfm`` without ``prepend_camera_name``).

**RobotCar Seasons v2** (hloc's ``pipelines/RobotCar``)::

    images/<condition>/<camera>/<timestamp>.jpg      overcast-reference (the map) and the queries
    3D-models/all-merged/all.nvm                     the reference model (NVM)
    intrinsics/{left,rear,right}_intrinsics.txt      one PINHOLE camera each (fx, fy, cx, cy lines)
    queries/<condition>_queries_with_intrinsics.txt  query lists (hloc writes them from the above)

Names are relative to ``images``; the submission names a query ``<camera>/<file name>``
(``prepend_camera_name``). RobotCar's NVM has no image sizes: its frames are 1024 x 1024.

The reference traversal (``db``) takes its poses and cameras from the model, the query traversals
(one per query list: ``night``, ...) their cameras from the list and no pose (the truth is the
benchmark server's): ingestion lists them, localization predicts their poses, the submission file
holds them. :func:`write_aachen_fixture` writes a dataset in exactly Aachen's layout from frames
of known pose, the truth kept aside in a submission file.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from night_pipeline.formats.colmap_model import read_model, write_model
from night_pipeline.formats.nvm import read_nvm
from night_pipeline.formats.poses_file import write_poses
from night_pipeline.formats.query_list import read_query_list, write_query_list
from night_pipeline.mapping.evaluate import POSE

METADATA_COLUMNS = [
    "frame_id", "camera", "file", "timestamp", "latitude", "longitude", "altitude", "heading_deg", *POSE,
]  # fmt: skip
REFERENCE = "db"


@dataclass(frozen=True)
class Layout:
    """Where a benchmark keeps its images, reference model and query lists (relative to its root);
    ``query_lists``: query set → list file; ``camera_in_name``: the submission names a query
    ``<camera folder>/<file>`` (RobotCar) instead of ``<file>`` (Aachen)."""

    name: str
    images: str
    model: str
    query_lists: dict[str, str]
    database_intrinsics: str | None = None
    camera_in_name: bool = False
    reference_prefix: str = ""  # model image names of the reference traversal start with it
    nvm_image_size: tuple[int, int] | None = None


LAYOUTS: dict[str, Layout] = {
    "aachen_v1_1": Layout(
        name="aachen_v1_1",
        images="images/images_upright",
        model="3D-models/aachen_v_1_1",
        query_lists={
            "night": "queries/night_time_queries_with_intrinsics.txt",
            "day": "queries/day_time_queries_with_intrinsics.txt",
        },
        database_intrinsics="3D-models/aachen_v_1_1/database_intrinsics_v1_1.txt",
        reference_prefix="db/",
    ),
    "robotcar_seasons": Layout(
        name="robotcar_seasons",
        images="images",
        model="3D-models/all-merged/all.nvm",
        query_lists={
            c: f"queries/{c}_queries_with_intrinsics.txt"
            for c in (
                "dawn",
                "dusk",
                "night",
                "night-rain",
                "overcast-summer",
                "overcast-winter",
                "rain",
                "snow",
                "sun",
            )
        },  # fmt: skip
        camera_in_name=True,
        reference_prefix="overcast-reference/",
        nvm_image_size=(1024, 1024),
    ),
}


def layout_of(name: str | Layout) -> Layout:
    if isinstance(name, Layout):
        return name
    if name not in LAYOUTS:
        raise ValueError(f"benchmark layout {name!r} unknown; known: {sorted(LAYOUTS)}")
    return LAYOUTS[name]


@dataclass(frozen=True)
class Benchmark:
    """A benchmark dataset read: the reference ``poses`` (name, camera, pose; names relative to
    the images folder), its ``cameras`` (camera name → entry), and per query set the
    ``queries`` (name → camera entry)."""

    layout: Layout
    root: Path
    poses: pd.DataFrame
    cameras: dict[str, dict]
    queries: dict[str, dict[str, dict]] = field(default_factory=dict)

    def submission_name(self, name: str) -> str:
        """The name the benchmark's submission file gives an image."""
        return submission_name(self.layout, name)


def submission_name(layout: str | Layout, path: str) -> str:
    """The name ``layout``'s submission file gives the image at ``path`` (any path ending in the
    benchmark's own folders): ``<file>`` (Aachen) or ``<camera folder>/<file>`` (RobotCar)."""
    parts = str(path).replace("\\", "/").split("/")
    return "/".join(parts[-2:]) if layout_of(layout).camera_in_name else parts[-1]


def _robotcar_intrinsics(root: Path, size: tuple[int, int]) -> dict[str, dict]:
    """``intrinsics/<camera>_intrinsics.txt`` (lines ``fx 400.0``, ``fy``, ``cx``, ``cy``, ...)
    as PINHOLE entries, as hloc's ``pipelines/RobotCar`` reads them."""
    cameras = {}
    for path in sorted((root / "intrinsics").glob("*_intrinsics.txt")):
        values = {}
        for line in path.read_text().splitlines():
            fields = line.split()
            if len(fields) == 2:
                values[fields[0]] = float(fields[1])
        missing = [k for k in ("fx", "fy", "cx", "cy") if k not in values]
        if missing:
            raise ValueError(f"{path}: lacks {missing}")
        cameras[path.name.removesuffix("_intrinsics.txt")] = {
            "model": "PINHOLE", "width": size[0], "height": size[1],
            **{k: values[k] for k in ("fx", "fy", "cx", "cy")},
        }  # fmt: skip
    return cameras


def read_benchmark(
    root: str | os.PathLike, layout: str | Layout, query_sets: Sequence[str] | None = ("night",)
) -> Benchmark:
    """Read a benchmark's reference model and query lists (``query_sets``; ``None``: every list
    the layout names that exists). A reference-model image outside the layout's reference prefix
    (Aachen's model also holds registered query images in some releases) is left out."""
    layout, root = layout_of(layout), Path(root)
    model_path = root / layout.model
    if not model_path.exists():
        raise ValueError(f"{layout.name}: no reference model at {model_path}")
    if model_path.suffix == ".nvm":
        size = layout.nvm_image_size or (0, 0)
        intrinsics = _robotcar_intrinsics(root, size)
        model = read_nvm(model_path, points=False)
        poses = model.poses[["name", *POSE]].copy()
        # RobotCar: the camera is the image's folder (overcast-reference/rear/<t>.jpg)
        poses.insert(1, "camera", [n.split("/")[-2] if "/" in n else "" for n in poses["name"]])
        unknown = sorted(set(poses["camera"]) - set(intrinsics))
        if unknown:
            raise ValueError(f"{layout.name}: images of camera(s) {unknown} but no intrinsics file for them")
        cameras = intrinsics
    else:
        model = read_model(model_path)
        poses, cameras = model.poses[["name", "camera", *POSE]].copy(), model.cameras
    if layout.reference_prefix:
        poses = poses[poses["name"].str.startswith(layout.reference_prefix)].reset_index(drop=True)
    lists = layout.query_lists if query_sets is None else {q: layout.query_lists[q] for q in query_sets}
    queries = {}
    for query_set, rel in lists.items():
        path = root / rel
        if path.is_file():
            queries[query_set] = read_query_list(path)
        elif query_sets is not None:
            raise ValueError(f"{layout.name}: query set {query_set!r} has no list at {path}")
    return Benchmark(layout, root, poses.sort_values("name", ignore_index=True), cameras, queries)


def _frame_id(name: str) -> str:
    """A frame id of an image name (its path without the suffix, ``/`` as ``__``)."""
    return str(Path(name).with_suffix("")).replace("\\", "/").replace("/", "__")


def raw_tables(bench: Benchmark) -> tuple[pd.DataFrame, dict[str, pd.DataFrame], dict[str, dict]]:
    """The raw layout's tables of a benchmark read: ``traversals`` (``db``: day, then one per
    query set: ``night`` night, ``day`` day, RobotCar's conditions by their names), ``metadata``
    per traversal (``file`` relative to the dataset's root; no GPS; queries without a pose) and
    ``cameras`` (the reference's ``db_<id>``, the queries' ``<set>_<k>``, one per distinct entry
    in the list's order)."""
    images = bench.layout.images
    cameras = {f"{REFERENCE}_{cid}": dict(entry) for cid, entry in bench.cameras.items()}
    rows = []
    for r in bench.poses.itertuples(index=False):
        rows.append({"frame_id": _frame_id(r.name), "camera": f"{REFERENCE}_{r.camera}",
                     "file": f"{images}/{r.name}", **{c: getattr(r, c) for c in POSE}})  # fmt: skip
    metadata = {REFERENCE: pd.DataFrame(rows, columns=METADATA_COLUMNS)}
    conditions = [(REFERENCE, "day")]
    for query_set, entries in bench.queries.items():
        named: dict[tuple, str] = {}
        rows = []
        for name, entry in entries.items():
            key = tuple(sorted((k, str(v)) for k, v in entry.items()))
            if key not in named:
                named[key] = f"{query_set}_{len(named) + 1}"
                cameras[named[key]] = dict(entry)
            rows.append({"frame_id": _frame_id(name), "camera": named[key], "file": f"{images}/{name}"})
        metadata[query_set] = pd.DataFrame(rows, columns=METADATA_COLUMNS)
        conditions.append((query_set, "night" if "night" in query_set else "day"))
    traversals = pd.DataFrame(
        [
            {"traversal": t, "condition": c, "cameras": " ".join(sorted(set(metadata[t]["camera"]))),
             "frames": len(metadata[t]), "source": bench.layout.name}
            for t, c in conditions
        ]
    )  # fmt: skip
    return traversals, metadata, cameras


QUERY_FOLDERS = {"night": "query/night/nexus5x", "day": "query/day/milestone"}  # as Aachen's own


def write_aachen_fixture(  # noqa: PLR0913  (where, from where, what, the truth's folder; one switch)
    out: str | os.PathLike,
    source_root: str | os.PathLike,
    frames: Mapping[str, pd.DataFrame],
    cameras: Mapping[str, Mapping],
    truth_dir: str | os.PathLike,
    *,
    camera_per_image: bool = False,
) -> Benchmark:
    """Write frames of known pose in exactly Aachen Day-Night v1.1's layout under ``out``:
    ``frames["db"]`` (``frame_id, camera, path`` relative to ``source_root``, pose columns) as
    database images and the reference model (``cameras.bin``, ``images.bin``, ``points3D.bin``
    as published: no rigs or frames files), ``frames["night"]`` (and ``frames["day"]``, if
    given; same columns) as night (day) query images with their intrinsics list (``cameras``:
    camera name → entry), their true poses as submission files
    ``<truth_dir>/<set>_time_queries_poses.txt`` (outside ``out``: the benchmark's server keeps
    them). Images are copied byte for byte (their suffix kept), so a run of the fixture reads the
    very pixels a run of the raw layout reads. ``camera_per_image``: the model gives every
    database image a camera of its own, as Aachen's published model does (else one per camera
    of ``frames``). Returns the fixture read back (:func:`read_benchmark`)."""
    layout, out, source_root = LAYOUTS["aachen_v1_1"], Path(out), Path(source_root)
    images = out / layout.images
    reference = frames[REFERENCE]
    query_sets = [q for q in QUERY_FOLDERS if q in frames]

    def place(table: pd.DataFrame, folder: str) -> list[str]:
        names = []
        for fid, rel in zip(table["frame_id"], table["path"], strict=True):
            name = f"{folder}/{fid}{Path(rel).suffix}"
            (images / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source_root / rel, images / name)
            names.append(name)
        return names

    if camera_per_image:
        ids = [str(i) for i in range(1, len(reference) + 1)]
        model_cameras = {i: cameras[c] for i, c in zip(ids, reference["camera"], strict=True)}
    else:
        by_name = {cam: str(i) for i, cam in enumerate(sorted(set(reference["camera"])), start=1)}
        ids = [by_name[c] for c in reference["camera"]]
        model_cameras = {i: cameras[c] for c, i in by_name.items()}
    ref = pd.DataFrame({"name": place(reference, "db"), "camera": ids})
    ref[POSE] = reference[POSE].to_numpy(float)
    write_model(out / layout.model, ref, model_cameras)
    for extra in ("rigs.bin", "frames.bin"):  # COLMAP >= 3.12 writes them; Aachen's model predates them
        (out / layout.model / extra).unlink(missing_ok=True)
    db_cameras = dict(zip(ref["name"], (cameras[c] for c in reference["camera"]), strict=True))
    write_query_list(out / layout.database_intrinsics, db_cameras)
    for query_set in query_sets:
        queries = frames[query_set]
        names = place(queries, QUERY_FOLDERS[query_set])
        write_query_list(
            out / layout.query_lists[query_set],
            dict(zip(names, (cameras[c] for c in queries["camera"]), strict=True)),
        )
        truth = pd.DataFrame({"name": [n.split("/")[-1] for n in names]})
        truth[POSE] = queries[POSE].to_numpy(float)
        Path(truth_dir).mkdir(parents=True, exist_ok=True)
        write_poses(Path(truth_dir) / f"{query_set}_time_queries_poses.txt", truth)
    return read_benchmark(out, layout, query_sets)


def names_match(bench: Benchmark, frame_ids: Sequence[str]) -> dict[str, str]:
    """Frame id (as :func:`raw_tables` gives it) → submission name, for the query frames among
    ``frame_ids`` (to write a run's poses under the names the benchmark takes)."""
    wanted = set(frame_ids)
    out = {}
    for entries in bench.queries.values():
        for name in entries:
            fid = _frame_id(name)
            if fid in wanted:
                out[fid] = bench.submission_name(name)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m night_pipeline.formats.benchmark_layout <raw_root> <out> <truth_dir> [--db day_1]
    [--night night_1] [--day day_2]``: a dataset in Aachen v1.1's layout from a raw layout's
    traversals (their frames, ``metadata.csv`` poses and ``cameras.json``), the truth aside."""
    import argparse
    import json

    parser = argparse.ArgumentParser(prog="python -m night_pipeline.formats.benchmark_layout")
    parser.add_argument("raw_root", type=Path, help="a dataset in the raw layout")
    parser.add_argument("out", type=Path, help="where to write the Aachen-layout dataset")
    parser.add_argument("truth_dir", type=Path, help="where to keep the queries' true poses")
    parser.add_argument("--db", default="day_1", help="the reference traversal (database images)")
    parser.add_argument("--night", default="night_1", help="the night query traversal")
    parser.add_argument("--day", default=None, help="a day query traversal (optional)")
    parser.add_argument(
        "--camera-per-image", action="store_true", help="one camera per database image, as Aachen's own model"
    )
    args = parser.parse_args(argv)
    chosen = {REFERENCE: args.db, "night": args.night, **({"day": args.day} if args.day else {})}
    frames = {
        role: pd.read_csv(args.raw_root / trav / "metadata.csv").rename(columns={"file": "path"})
        for role, trav in chosen.items()
    }
    cameras = json.loads((args.raw_root / "cameras.json").read_text())
    bench = write_aachen_fixture(
        args.out, args.raw_root, frames, cameras, args.truth_dir, camera_per_image=args.camera_per_image
    )
    sets = {q: len(v) for q, v in bench.queries.items()}
    print(f"{args.out}: {len(bench.poses)} database images, queries {sets}; truth in {args.truth_dir}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
