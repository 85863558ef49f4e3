"""COLMAP reference models: two cameras of different models, binary and text, read back to the
same camera → world poses and the same parameters."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from night_pipeline.formats.colmap_model import (
    camera_entry,
    colmap_camera,
    parameter_names,
    read_model,
    write_model,
)
from night_pipeline.geometry import camera_rotation, quaternion_to_rotation, rotation_to_quaternion

CAMERAS = {
    "1": {
        "model": "SIMPLE_RADIAL",
        "width": 640,
        "height": 480,
        "f": 500.5,
        "cx": 320.25,
        "cy": 240.75,
        "k": -0.0125,
    },
    "2": {
        "model": "OPENCV",
        "width": 800,
        "height": 600,
        "fx": 610.0,
        "fy": 612.5,
        "cx": 401.0,
        "cy": 299.5,
        "k1": 0.01,
        "k2": -0.002,
        "p1": 0.0003,
        "p2": -0.0004,
    },
}


def pose_table() -> pd.DataFrame:
    rows = []
    for i, (heading, pitch, roll) in enumerate([(0.1, 0.0, 0.0), (1.3, 0.2, -0.1), (-2.5, -0.3, 0.4)]):
        q = rotation_to_quaternion(camera_rotation(heading, pitch, roll))
        rows.append(
            {
                "name": f"db/{i:03d}.jpg",
                "camera": "1" if i < 2 else "2",
                "x": 10.0 * i - 3.5,
                "y": 2.0 + i,
                "z": 1.5 - 0.25 * i,
                "qw": q[0],
                "qx": q[1],
                "qy": q[2],
                "qz": q[3],
            }
        )
    return pd.DataFrame(rows)


@pytest.mark.parametrize("text", [False, True], ids=["bin", "txt"])
def test_model_round_trip_keeps_poses_and_cameras(tmp_path, text):
    poses = pose_table()
    write_model(tmp_path, poses, CAMERAS, text=text)
    ext = ".txt" if text else ".bin"
    # COLMAP 3.12 and later add rigs and frames beside the three files older readers take
    assert {f"cameras{ext}", f"images{ext}", f"points3D{ext}"} <= {p.name for p in tmp_path.iterdir()}
    model = read_model(tmp_path)
    assert model.cameras == CAMERAS
    assert model.poses["name"].tolist() == poses["name"].tolist()
    assert model.poses["camera"].tolist() == ["1", "1", "2"]
    cols = ["x", "y", "z", "qw", "qx", "qy", "qz"]
    np.testing.assert_allclose(model.poses[cols].to_numpy(), poses[cols].to_numpy(), atol=1e-9, rtol=0)
    assert len(model.points3D) == 0


def test_model_stores_world_to_camera_as_colmap_does(tmp_path):
    """The file holds cam_from_world: pycolmap's own projection of a point in front of the
    camera lands where the pinhole formula with R_wc and the centre puts it."""
    import pycolmap

    poses = pose_table().iloc[:1]
    cams = {
        "7": {
            "model": "PINHOLE",
            "width": 640,
            "height": 480,
            "fx": 500.0,
            "fy": 500.0,
            "cx": 320.0,
            "cy": 240.0,
        }
    }
    write_model(tmp_path, poses.assign(camera="7"), cams)
    rec = pycolmap.Reconstruction(str(tmp_path))
    image = next(iter(rec.images.values()))
    assert image.camera_id == 7
    c = poses[["x", "y", "z"]].to_numpy()[0]
    r_wc = quaternion_to_rotation(poses[["qw", "qx", "qy", "qz"]].to_numpy()[0])
    point = c + r_wc @ np.array([0.4, -0.2, 5.0])  # 5 m ahead, right and up of the axis
    np.testing.assert_allclose(image.projection_center(), c, atol=1e-9)
    np.testing.assert_allclose(
        image.project_point(point), [320 + 500 * 0.4 / 5, 240 - 500 * 0.2 / 5], atol=1e-6
    )


def test_model_reads_colmap_text_written_by_hand(tmp_path):
    """A text model as COLMAP writes it (QW QX QY QZ TX TY TZ of world → camera): an identity
    rotation with t = (1, 2, 3) is the centre (-1, -2, -3); a 90° turn about z is R_wc = R_cw^T."""
    (tmp_path / "cameras.txt").write_text("# Camera list\n3 RADIAL 100 80 90 50 40 0.1 -0.01\n")
    s = np.sqrt(0.5)
    (tmp_path / "images.txt").write_text(
        f"# Image list\n1 1 0 0 0 1 2 3 3 a.png\n\n2 {s} 0 0 {s} 0 0 0 3 b.png\n\n"
    )
    (tmp_path / "points3D.txt").write_text("# none\n")
    model = read_model(tmp_path)
    assert model.cameras == {
        "3": {
            "model": "RADIAL",
            "width": 100,
            "height": 80,
            "f": 90.0,
            "cx": 50.0,
            "cy": 40.0,
            "k1": 0.1,
            "k2": -0.01,
        }
    }
    a, b = model.poses.iloc[0], model.poses.iloc[1]
    np.testing.assert_allclose(a[["x", "y", "z"]].to_numpy(float), [-1, -2, -3], atol=1e-12)
    np.testing.assert_allclose(a[["qw", "qx", "qy", "qz"]].to_numpy(float), [1, 0, 0, 0], atol=1e-12)
    r_cw = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(
        quaternion_to_rotation(b[["qw", "qx", "qy", "qz"]].to_numpy(float)), r_cw.T, atol=1e-12
    )


def test_every_model_named_keeps_its_parameters():
    assert parameter_names("pinhole") == ["fx", "fy", "cx", "cy"]
    assert parameter_names("RADIAL") == ["f", "cx", "cy", "k1", "k2"]
    for entry in CAMERAS.values():
        assert camera_entry(colmap_camera(entry)) == entry
    with pytest.raises(ValueError, match="unknown COLMAP camera model 'FISHEYE_X'"):
        parameter_names("FISHEYE_X")
    with pytest.raises(ValueError, match=r"camera 'left': a OPENCV camera needs \['p2'\]"):
        colmap_camera({k: v for k, v in CAMERAS["2"].items() if k != "p2"}, where="camera 'left'")


def test_bad_models_are_named(tmp_path):
    with pytest.raises(ValueError, match="expected cameras, images and points3D"):
        read_model(tmp_path)
    with pytest.raises(ValueError, match=r"camera\(s\) \['9'\] of the pose table have no entry"):
        write_model(tmp_path, pose_table().assign(camera="9"), CAMERAS)
    with pytest.raises(ValueError, match="1 image"):
        write_model(tmp_path, pose_table().assign(x=[0.0, np.nan, 1.0]), CAMERAS)
    assert not list(tmp_path.iterdir())
