import numpy as np
import pytest

from night_pipeline.localization.baselines import (
    global_descriptor,
    mean_pose,
    mean_quaternion,
    nearest_neighbour,
)
from night_pipeline.localization.data import FrameInputs, FrameSource, PoseFrameDataset
from night_pipeline.localization.errors import pose_targets, rotation_error_deg


def test_mean_pose_of_a_toy_trajectory():
    q = np.array(
        [
            [1.0, 0.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0, 0.0],
            [np.cos(0.1), 0, 0, np.sin(0.1)],
            [np.cos(0.1), 0, 0, -np.sin(0.1)],
        ]
    )
    poses = np.column_stack([np.arange(4.0), np.zeros(4), np.ones(4), q])
    mp = mean_pose(poses)
    np.testing.assert_allclose(mp[:3], [1.5, 0.0, 1.0])
    assert rotation_error_deg(mp[None, 3:], np.array([[1.0, 0, 0, 0]]))[0] == pytest.approx(0.0, abs=1e-6)
    assert mean_quaternion(q[:1])[0] == pytest.approx(1.0)


def test_nearest_neighbour_finds_the_same_place(toy):
    index = toy["frame_index"]
    train, test = index[index["traversal"] == "day_1"], index[index["traversal"] == "day_2"]

    def desc(frames):
        ds = PoseFrameDataset(frames, FrameSource(toy["root"]), FrameInputs(cache=False))
        return np.stack([global_descriptor(ds.read(i), (24, 20)) for i in range(len(ds))])

    best, sim = nearest_neighbour(desc(train), desc(test))
    np.testing.assert_array_equal(best, np.arange(len(test)))  # test frame i is 0.4 m past train frame i
    assert np.all(sim > 0.9)
    err = np.linalg.norm(pose_targets(train)[best, :3] - pose_targets(test)[:, :3], axis=1)
    assert err.max() < 0.5
