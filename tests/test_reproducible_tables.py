"""Two runs of map localization from scratch, at one commit, give identical tables.

Built on the wall scene of ``tests/conftest.py`` (a facade with exact geometry): the day map is
built twice into fresh folders, and the ``map_localization`` nodes run twice on it — once in this
process, once in two worker processes with the frame index handed over in another row order — and
every per-frame record, the comparison table and the pose files must be equal to the last bit.
The night frames are dim and noisy, so several queries sit near the inlier threshold, where
pycolmap's LO-RANSAC decides: an unseeded RANSAC (pycolmap's default ``random_seed = -1``) flips
such outcomes from run to run; its answer must not depend on what ran before it in the process.
"""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest

from night_pipeline.mapping.localize import estimate_pose
from night_pipeline.mapping.sfm_map import SfMMap, build_map
from night_pipeline.pipelines.map_localization.nodes import (
    localize_on_map,
    map_localization_poses,
    summarise_map_localization,
)


@pytest.fixture(scope="module")
def scene(wall_scene, wall):
    root = wall_scene["root"]
    bright = wall.texture(0)
    rng = np.random.default_rng(5)
    day = wall.frame_table(root, bright, [0.5, 2.5, 4.5, 6.5], "day_2")
    dim = np.clip(bright * 0.05 + rng.normal(0, 2.0, bright.shape), 0, 255).astype(np.uint8)
    xs = np.arange(0.25, 8.0, 0.5)
    night = wall.frame_table(root, dim, xs, "night_1", "night")
    frame_index = pd.concat([wall_scene["frames"], day, night], ignore_index=True)
    split = frame_index[["frame_id"]].assign(
        split="test", place_id=[f"P{int(x // 2)}" for x in frame_index["x"]]
    )
    converted = {}
    for r in night.itertuples(index=False):
        centre, rotation = wall.pose_at(r.x)
        view = wall.render(bright, centre, rotation).astype(np.float32)
        noisy = np.clip(view * 0.6 + rng.normal(0, 18.0, view.shape), 0, 255).astype(np.uint8)
        converted[f"clahe/{r.frame_id}"] = noisy
    patches = pd.DataFrame(columns=["patch_id", "split", "night_frame_id", "patch_x0", "patch_y0", "size"])
    return {
        "root": root,
        "frame_index": frame_index,
        "split": split,
        "converted": converted,
        "patches": patches,
    }


def _map(wall_scene, wall, folder) -> tuple[SfMMap, dict]:
    stats = build_map(
        wall_scene["frames"],
        wall_scene["root"],
        wall.INTRINSICS,
        folder,
        features=wall.FAST_SIFT,
        min_points=100,
        progress=False,
        name="day_1",
    )
    return SfMMap(folder), stats


def _point_ids(sfm: SfMMap) -> np.ndarray:
    return np.array(sorted(int(i) for i in sfm.reconstruction.point3D_ids()), np.int64)


def _params(test_parameters, scene, workers: int) -> tuple[dict, dict]:
    run = copy.deepcopy(test_parameters["map_localization"]["run"])
    run["raw_root"] = str(scene["root"])
    run["queries"]["baselines"] = {}
    run["queries"]["composites"] = {}
    run["localize"].update(k=3, retrievals=["global", "oracle"], workers=workers)
    return run, copy.deepcopy(test_parameters["map_localization"]["evaluation"])


def _run(sfm, scene, run, evaluation, frame_index):
    errors = localize_on_map(
        {"sift": sfm}, frame_index, scene["split"], scene["converted"], {}, scene["patches"], run
    )
    table, figure = summarise_map_localization(errors, evaluation)
    import matplotlib.pyplot as plt

    plt.close(figure)
    return errors, table, map_localization_poses(errors)


def test_two_runs_from_scratch_give_identical_tables(scene, wall_scene, wall, test_parameters, tmp_path):
    map_a, stats_a = _map(wall_scene, wall, tmp_path / "a" / "map")
    map_b, stats_b = _map(wall_scene, wall, tmp_path / "b" / "map")
    assert {k: v for k, v in stats_a.items() if k != "seconds"} == {
        k: v for k, v in stats_b.items() if k != "seconds"
    }
    ids_a, ids_b = _point_ids(map_a), _point_ids(map_b)
    assert np.array_equal(ids_a, ids_b) and np.array_equal(map_a.xyz(ids_a), map_b.xyz(ids_b))

    run_a, evaluation = _params(test_parameters, scene, workers=1)
    run_b, _ = _params(test_parameters, scene, workers=2)
    shuffled = scene["frame_index"].sample(frac=1.0, random_state=3).reset_index(drop=True)
    errors_a, table_a, poses_a = _run(map_a, scene, run_a, evaluation, scene["frame_index"])
    errors_b, table_b, poses_b = _run(map_b, scene, run_b, evaluation, shuffled)

    # the scene is not trivial: the night frames as they are fail, the noisy conversions partly
    night = errors_a[errors_a["input"] != "day as is"]
    assert (night["status"] == "localized").any() and (night["status"] != "localized").any()
    pd.testing.assert_frame_equal(errors_a, errors_b, check_exact=True)
    pd.testing.assert_frame_equal(table_a, table_b, check_exact=True)
    assert poses_a == poses_b


def test_the_pose_solver_answers_the_same_whatever_ran_before(wall_map):
    """LO-RANSAC seeded per call: the same correspondences give the same pose and inliers after
    other problems were solved in the process (a RANSAC drawing from a process-wide or unseeded
    generator would not), and a borderline problem stays on its side of the threshold."""
    sfm, _ = wall_map
    rng = np.random.default_rng(7)
    ids = _point_ids(sfm)[:40]
    p3d = sfm.xyz(ids)
    K = sfm.intrinsics.matrix
    centre = p3d.mean(0) - np.array([0.0, 10.0, 0.0])
    cam = p3d - centre  # looking north: camera x = world x, camera y = -world z, depth = world y
    p2d = np.c_[K[0, 0] * cam[:, 0] / cam[:, 1] + K[0, 2], -K[1, 1] * cam[:, 2] / cam[:, 1] + K[1, 2]] + 0.5
    inliers = 14
    p2d[inliers:] = rng.uniform(
        [0, 0], [sfm.intrinsics.width, sfm.intrinsics.height], (len(p2d) - inliers, 2)
    )
    options = {"max_error_px": 8.0, "min_matches": 8, "min_inliers": 8}
    first = estimate_pose(p2d, p3d, sfm, **options)
    for _ in range(20):  # unrelated problems in between
        estimate_pose(rng.uniform(0, 200, (30, 2)), rng.uniform(-5, 5, (30, 3)) + [0, 10, 0], sfm, **options)
    again = estimate_pose(p2d, p3d, sfm, **options)
    assert first.status == "localized" and first.inliers >= inliers
    assert (again.status, again.inliers, again.pose) == (first.status, first.inliers, first.pose)
