"""A COLMAP reconstruction with the known poses, and its points triangulated by pycolmap.

As hloc's ``triangulation.py``: the reference model (cameras, images with their poses and
keypoints) goes into a COLMAP database with the verified matches, and
``pycolmap.triangulate_points`` triangulates, merges and filters tracks with the poses held fixed.
"""

from __future__ import annotations

import contextlib
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from night_pipeline import checks
from night_pipeline.geometry import Intrinsics


@contextlib.contextmanager
def quiet_colmap(verbose: bool = False) -> Iterator[None]:
    """COLMAP's log at error level only, unless ``verbose``."""
    import pycolmap

    if verbose:
        yield
        return
    before = pycolmap.logging.minloglevel
    # glog: 0 info, 1 warning, 2 error; pycolmap warns of every image it cannot read for colours
    pycolmap.logging.minloglevel = 2
    try:
        yield
    finally:
        pycolmap.logging.minloglevel = before


def colmap_camera(intrinsics: Intrinsics, camera_id: int = 1):
    """A pinhole ``pycolmap.Camera`` (the raw layout's ``cameras.json`` uses COLMAP's pixel origin)."""
    import pycolmap

    return pycolmap.Camera(
        model="PINHOLE",
        width=int(intrinsics.width),
        height=int(intrinsics.height),
        params=[intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy],
        camera_id=int(camera_id),
    )


def cam_from_world(centre: np.ndarray, rotation_wc: np.ndarray):
    """``pycolmap.Rigid3d`` world-to-camera of a pose given as camera centre and ``R_wc``."""
    import pycolmap

    R_cw = np.asarray(rotation_wc, float).T
    return pycolmap.Rigid3d(pycolmap.Rotation3d(R_cw), -R_cw @ np.asarray(centre, float))


def reference_reconstruction(  # noqa: PLR0913  (the images' names, poses, cameras, keypoints)
    names: list[str],
    centres: np.ndarray,
    rotations: np.ndarray,
    cameras: Intrinsics | Mapping[str, Mapping],
    keypoints: Mapping[str, np.ndarray],
    *,
    image_cameras: Sequence[str] | None = None,
):
    """A reconstruction of ``names`` registered at their known poses, each image holding its
    keypoints (COLMAP pixel coordinates) and no 3-D point yet. ``cameras``: one pinhole camera of
    every image, or camera name → entry (any COLMAP model) with ``image_cameras`` naming each
    image's; COLMAP's camera ids follow the sorted names."""
    import pycolmap

    rec = pycolmap.Reconstruction()
    if isinstance(cameras, Intrinsics):
        rec.add_camera_with_trivial_rig(colmap_camera(cameras))
        camera_ids = [1] * len(names)
    else:
        from night_pipeline.formats.colmap_model import colmap_camera as camera_of_entry

        if image_cameras is None or len(image_cameras) != len(names):
            raise ValueError("reference_reconstruction: cameras by name need image_cameras, one per image")
        ids = {name: i for i, name in enumerate(sorted(cameras), start=1)}
        for name, camera_id in ids.items():
            entry = cameras[name]
            rec.add_camera_with_trivial_rig(camera_of_entry(entry, camera_id, where=f"camera {name!r}"))
        camera_ids = [ids[c] for c in image_cameras]
    for image_id, (name, c, r, camera_id) in enumerate(
        zip(names, centres, rotations, camera_ids, strict=True), start=1
    ):
        kps = np.asarray(keypoints[name], np.float64).reshape(-1, 2)
        image = pycolmap.Image(name=name, keypoints=kps, camera_id=camera_id, image_id=image_id)
        rec.add_image_with_trivial_frame(image, cam_from_world(c, r))
    return rec


# pycolmap's point triangulation settings used here, and their defaults (``mapping.build.triangulation``)
TRIANGULATION_DEFAULTS: dict[str, Any] = {
    "min_angle_deg": 1.5,  # smallest triangulation angle kept
    "max_reprojection_px": 4.0,  # observations farther from their point are filtered
    "num_threads": 1,
    "verbose": False,  # COLMAP's own log
}


def triangulate(
    reference,
    keypoints: Mapping[str, np.ndarray],
    matches: Mapping[tuple[str, str], np.ndarray],
    **options: Any,
):
    """Triangulate the verified ``matches`` (``{(name0, name1): (M, 2) indices}``) into
    ``reference`` with its poses fixed; returns the triangulated reconstruction. ``options``: the
    keys of :data:`TRIANGULATION_DEFAULTS`."""
    import pycolmap

    o = checks.with_defaults(TRIANGULATION_DEFAULTS, options, "mapping.build.triangulation")
    min_angle_deg, max_reprojection_px = o["min_angle_deg"], o["max_reprojection_px"]
    num_threads, verbose = o["num_threads"], o["verbose"]

    ids = {image.name: image_id for image_id, image in reference.images.items()}
    with tempfile.TemporaryDirectory(prefix="night_pipeline_colmap_") as tmp:
        db_path = Path(tmp) / "database.db"
        with pycolmap.Database.open(str(db_path)) as db:
            for camera in reference.cameras.values():
                db.write_camera(camera, use_camera_id=True)
            for rig in reference.rigs.values():
                db.write_rig(rig, use_rig_id=True)
            for frame in reference.frames.values():
                db.write_frame(frame, use_frame_id=True)
            for image in reference.images.values():
                db.write_image(image, use_image_id=True)
            for name, image_id in ids.items():
                db.write_keypoints(image_id, np.asarray(keypoints[name], np.float32).reshape(-1, 2))
            for (name0, name1), pair_matches in matches.items():
                m = np.asarray(pair_matches, np.uint32).reshape(-1, 2)
                db.write_matches(ids[name0], ids[name1], m)
                db.write_two_view_geometry(
                    ids[name0],
                    ids[name1],
                    pycolmap.TwoViewGeometry(
                        config=pycolmap.TwoViewGeometryConfiguration.CALIBRATED, inlier_matches=m
                    ),
                )
        options = pycolmap.IncrementalPipelineOptions()
        options.extract_colors = False
        options.num_threads = int(num_threads)
        options.triangulation.min_angle = float(min_angle_deg)
        options.random_seed = 0
        options.triangulation.random_seed = 0
        options.mapper.filter_max_reproj_error = float(max_reprojection_px)
        options.mapper.filter_min_tri_angle = float(min_angle_deg)
        out = Path(tmp) / "model"
        out.mkdir()
        with quiet_colmap(verbose):
            return pycolmap.triangulate_points(reference, db_path, tmp, out, options=options)


def map_statistics(reconstruction) -> dict:
    """Registered images, 3-D points, mean track length and mean reprojection error (px)."""
    n_points = int(reconstruction.num_points3D())
    return {
        "registered_frames": int(reconstruction.num_reg_images()),
        "points3D": n_points,
        "observations": int(reconstruction.compute_num_observations()),
        "mean_track_length": float(reconstruction.compute_mean_track_length()) if n_points else 0.0,
        "mean_reprojection_error_px": float(reconstruction.compute_mean_reprojection_error())
        if n_points
        else float("nan"),
    }
