"""NVM_V3: the quaternion is world → camera and the triple after it the camera centre."""

from __future__ import annotations

import numpy as np
import pytest

from night_pipeline.formats.colmap_model import write_model
from night_pipeline.formats.nvm import read_nvm
from night_pipeline.geometry import Pose, quaternion_to_rotation

S = np.sqrt(0.5)
# image a: R_cw a quarter turn about z, centre (1, 2, 3); image b: no rotation, centre (-4, 0, 0.5)
NVM = f"""NVM_V3

2
db/a.jpg 1000.5 {S} 0 0 {S} 1 2 3 -0.02 0
db/b.jpg 900 1 0 0 0 -4 0 0.5 0 0

2
1 2 8 255 0 0 2 0 5 10.5 -3 1 7 -1 2
0 0 0 1 2 3 1 1 0 0 0

0
"""
INTRINSICS = {
    "db/a.jpg": {
        "model": "SIMPLE_RADIAL",
        "width": 1600,
        "height": 1200,
        "f": 1000.5,
        "cx": 800.0,
        "cy": 600.0,
        "k": 0.01,
    },
    "db/b.jpg": {
        "model": "SIMPLE_RADIAL",
        "width": 1200,
        "height": 1600,
        "f": 900.0,
        "cx": 600.0,
        "cy": 800.0,
        "k": 0.0,
    },
}


def test_nvm_poses_are_centres_and_camera_to_world(tmp_path):
    path = tmp_path / "model.nvm"
    path.write_text(NVM)
    model = read_nvm(path, INTRINSICS)
    a, b = (model.poses.iloc[i] for i in range(2))
    assert a["name"] == "db/a.jpg" and a["camera"] == "db/a.jpg"
    assert (a["nvm_focal"], a["nvm_radial"]) == (1000.5, -0.02)
    pose = Pose(
        a[["x", "y", "z"]].to_numpy(float),
        quaternion_to_rotation(a[["qw", "qx", "qy", "qz"]].to_numpy(float)),
    )
    np.testing.assert_allclose(pose.centre, [1, 2, 3])
    # X_c = R_cw (X_w - c) with R_cw = [[0,-1,0],[1,0,0],[0,0,1]]: (1, 1, 8) is 1 right, 5 ahead
    np.testing.assert_allclose(
        pose.world_to_camera(np.array([[1.0, 1.0, 8.0]])), [[1.0, 0.0, 5.0]], atol=1e-12
    )
    np.testing.assert_allclose(
        b[["x", "y", "z", "qw", "qx", "qy", "qz"]].to_numpy(float), [-4, 0, 0.5, 1, 0, 0, 0]
    )
    assert model.cameras == INTRINSICS
    assert model.points3D[["x", "y", "z", "track_length"]].to_numpy().tolist() == [[1, 2, 8, 2], [0, 0, 0, 1]]


def test_nvm_to_colmap_gives_hlocs_translation(tmp_path):
    """hloc's colmap_from_nvm: t = -R(q) c with the NVM quaternion as COLMAP's qvec."""
    import pycolmap

    path = tmp_path / "model.nvm"
    path.write_text(NVM)
    model = read_nvm(path, INTRINSICS, points=False)
    assert model.points3D.empty
    write_model(tmp_path / "sfm", model.poses, model.cameras)
    rec = pycolmap.Reconstruction(str(tmp_path / "sfm"))
    image = rec.find_image_with_name("db/a.jpg")
    r_cw = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(image.cam_from_world().rotation.matrix(), r_cw, atol=1e-12)
    np.testing.assert_allclose(image.cam_from_world().translation, -r_cw @ [1, 2, 3], atol=1e-12)
    assert rec.cameras[image.camera_id].model.name == "SIMPLE_RADIAL"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("NVM_V2\n", r"model.nvm:1: not an NVM_V3 file"),
        ("NVM_V3_R9T\n1\n", r"model.nvm:1: NVM_V3_R9T \(rotation matrices\) is not read"),
        ("NVM_V3\n\nx\n", r"model.nvm:3: expected the number of images, got 'x'"),
        ("NVM_V3\n2\na.jpg 1 1 0 0 0 0 0 0 0 0\n", r"model.nvm: ends before its last image line"),
        ("NVM_V3\n1\na.jpg 1 1 0 0\n", r"model.nvm:3: expected 'name f qw qx qy qz cx cy cz r 0', got 5"),
        (
            "NVM_V3\n1\na.jpg 1 1 0 zero 0 0 0 0 0 0\n",
            r"model.nvm:3: could not convert string to float: 'zero'",
        ),
        ("NVM_V3\n1\na.jpg 1 0 0 0 0 0 0 0 0 0\n", r"model.nvm:3: the pose must be finite with a non-zero"),
        (
            "NVM_V3\n2\na.jpg 1 1 0 0 0 0 0 0 0 0\na.jpg 1 1 0 0 0 0 0 0 0 0\n",
            r"model.nvm:4: image 'a.jpg' already on line 3",
        ),
        (
            "NVM_V3\n1\na.jpg 1 1 0 0 0 0 0 0 0 0\n1\n0 0 0 1 2 3 2 0 0 1 1\n",
            r"model.nvm:5: expected 'x y z r g b n' and n measurements",
        ),
    ],
)
def test_bad_nvm_files_are_named_by_line(tmp_path, text, message):
    path = tmp_path / "model.nvm"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_nvm(path)


def test_nvm_images_without_intrinsics_are_named(tmp_path):
    path = tmp_path / "model.nvm"
    path.write_text(NVM)
    with pytest.raises(ValueError, match=r"1 image\(s\) have no intrinsics, e.g. \['db/b.jpg'\]"):
        read_nvm(path, {"db/a.jpg": INTRINSICS["db/a.jpg"]})
