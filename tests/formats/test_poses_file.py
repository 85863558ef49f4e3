"""The submission file: world → camera lines written from camera → world tables, read back, and
scored against a truth file or table with the benchmark's thresholds."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from night_pipeline.formats.poses_file import (
    camera_to_world,
    evaluate_poses,
    read_poses,
    world_to_camera,
    write_poses,
)
from night_pipeline.geometry import camera_rotation, quaternion_to_rotation, rotation_to_quaternion
from night_pipeline.mapping.triangulation import cam_from_world

POSE = ["x", "y", "z", "qw", "qx", "qy", "qz"]


def table(n: int = 5, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        r = camera_rotation(*rng.uniform(-np.pi, np.pi, 3))
        rows.append([f"query/night/IMG_{i}.jpg", *rng.uniform(-300, 300, 3), *rotation_to_quaternion(r)])
    return pd.DataFrame(rows, columns=["name", *POSE])


def test_lines_are_world_to_camera_as_hloc_writes_them(tmp_path):
    """hloc's write_poses: ``name`` then ``cam_from_world.rotation.quat[[3, 0, 1, 2]]`` and
    ``cam_from_world.translation``."""
    poses = table(2)
    write_poses(tmp_path / "poses.txt", poses)
    lines = (tmp_path / "poses.txt").read_text().splitlines()
    for line, (_, row) in zip(lines, poses.iterrows(), strict=True):
        name, *values = line.split()
        rigid = cam_from_world(row[["x", "y", "z"]].to_numpy(float), _r(row))
        q = rigid.rotation.quat[[3, 0, 1, 2]]
        hloc = np.r_[q * np.sign(q[0]), rigid.translation]  # q and -q are one rotation; qw >= 0 kept
        assert name == row["name"]
        np.testing.assert_allclose(np.array(values, float), hloc, atol=1e-9)


def _r(row):
    return quaternion_to_rotation(row[["qw", "qx", "qy", "qz"]].to_numpy(float))


def test_known_conversion():
    # centre (1, 2, 3), R_wc a quarter turn about z: R_cw = R_wc^T, t = -R_cw c
    s = np.sqrt(0.5)
    qt = world_to_camera([[1.0, 2.0, 3.0, s, 0.0, 0.0, s]])
    np.testing.assert_allclose(qt, [[s, 0.0, 0.0, -s, -2.0, 1.0, -3.0]], atol=1e-12)
    np.testing.assert_allclose(camera_to_world(qt), [[1.0, 2.0, 3.0, s, 0.0, 0.0, s]], atol=1e-12)


def test_round_trip_to_1e9_and_failures_left_out(tmp_path):
    poses = table(6)
    poses.loc[2, POSE] = np.nan  # not localized: no line
    assert write_poses(tmp_path / "poses.txt", poses) == 5
    back = read_poses(tmp_path / "poses.txt")
    kept = poses.drop(index=2).reset_index(drop=True)
    assert back["name"].tolist() == kept["name"].tolist()
    np.testing.assert_allclose(back[POSE].to_numpy(), kept[POSE].to_numpy(), atol=1e-9, rtol=0)


def test_evaluation_counts_shares_missing_and_unknown(tmp_path):
    truth = table(4)
    pred = truth.copy()
    pred.loc[0, "x"] += 0.1  # within (0.25 m, 2°)
    pred.loc[1, "y"] += 0.3  # within (0.5 m, 5°) only
    # 3° about the optical axis of query 2: within (0.5 m, 5°), not (0.25 m, 2°)
    r = _r(pred.loc[2]) @ camera_rotation(np.pi / 2, 0.0, np.radians(3.0)) @ camera_rotation(np.pi / 2).T
    pred.loc[2, ["qw", "qx", "qy", "qz"]] = rotation_to_quaternion(r)
    pred = pred.drop(index=3)  # query 3 missing: a failure
    pred.loc[9] = ["db/not_a_query.jpg", 0, 0, 0, 1, 0, 0, 0]
    write_poses(tmp_path / "pred.txt", pred)
    write_poses(tmp_path / "truth.txt", truth)
    per_query, summary = evaluate_poses(tmp_path / "pred.txt", tmp_path / "truth.txt")
    assert summary["queries"] == 4 and summary["localized"] == 3 and summary["missing"] == 1
    assert summary["unknown"] == 1 and summary["unknown_names"] == ["db/not_a_query.jpg"]
    assert summary["within_0.25m_2deg"] == 0.25
    assert summary["within_0.5m_5deg"] == 0.75
    assert summary["within_5m_10deg"] == 0.75
    np.testing.assert_allclose(per_query["translation_error_m"].iloc[:3], [0.1, 0.3, 0.0], atol=1e-6)
    np.testing.assert_allclose(per_query["rotation_error_deg"].iloc[2], 3.0, atol=1e-6)
    assert per_query["translation_error_m"].iloc[3] == np.inf
    # the truth as the project's frame table (frame_id, camera → world) gives the same
    frames = truth.rename(columns={"name": "frame_id"}).assign(traversal="night_1")
    _, again = evaluate_poses(tmp_path / "pred.txt", frames, name_column="frame_id")
    assert again == summary


def test_bad_files_and_tables_are_named(tmp_path):
    path = tmp_path / "poses.txt"
    line = "a.jpg 1 0 0 0 1 2 3"
    for text, message in [
        (f"{line}\n{line}\n", r"poses.txt:2: 'a.jpg' already given on line 1"),
        ("a.jpg 1 0 0 0 1 2\n", r"poses.txt:1: expected 'name qw qx qy qz tx ty tz', got 7"),
        ("a.jpg 0 0 0 0 1 2 3\n", r"poses.txt:1: the pose must be finite with a non-zero quaternion"),
        ("a.jpg 1 0 0 0 1 inf 3\n", r"poses.txt:1: the pose must be finite"),
        ("a.jpg 1 0 0 0 1 two 3\n", r"poses.txt:1: could not convert"),
    ]:
        path.write_text(text)
        with pytest.raises(ValueError, match=message):
            read_poses(path)
    poses = table(2)
    with pytest.raises(ValueError, match=r"name\(s\) \['query/night/IMG_0.jpg'\] appear more than once"):
        write_poses(tmp_path / "dup.txt", pd.concat([poses, poses.iloc[:1]]))
    assert not (tmp_path / "dup.txt").exists()
    with pytest.raises(ValueError, match="no predicted name is in the truth"):
        evaluate_poses(poses.assign(name=["x", "y"]), poses)
    with pytest.raises(ValueError, match=r"the truth names \['query/night/IMG_1.jpg'\] more than once"):
        evaluate_poses(poses, pd.concat([poses, poses.iloc[1:]]))
    with pytest.raises(ValueError, match=r"1 true quer\(ies\) without a pose"):
        evaluate_poses(poses, poses.assign(x=[0.0, np.nan]))


def test_submission_files_score_as_the_pipeline_scores(tmp_path):
    """The per-frame table map_localization writes (per_frame_errors), cut into one pose file per
    input and retrieval: each file, scored against the frame table, gives the shares of the
    table's own errors; failures have no line."""
    from night_pipeline.formats.poses_file import submission_files
    from night_pipeline.localization.errors import share_within
    from night_pipeline.mapping.evaluate import per_frame_errors

    truth = table(4, seed=1)
    frames = truth.rename(columns={"name": "frame_id"}).assign(
        traversal="night_1", condition="night", place_id=[0, 0, 1, 1]
    )
    records = []
    for name, shift in (("night as is", 0.3), ("night → clahe", 0.1)):
        for retrieval in ("global", "oracle"):
            for i, row in truth.iterrows():
                pose = row[POSE].to_numpy(float) + [shift * i, 0, 0, 0, 0, 0, 0]
                failed = name == "night as is" and i == 3
                records.append(
                    {
                        "frame_id": row["name"],
                        "input": name,
                        "retrieval": retrieval,
                        "status": "failed" if failed else "localized",
                        "reason": "",
                        **dict(zip(POSE, np.full(7, np.nan) if failed else pose, strict=True)),
                    }
                )
    per_frame = per_frame_errors(pd.DataFrame(records), frames)
    files = submission_files(per_frame)
    assert sorted(files) == [
        "night_as_is/global/poses",
        "night_as_is/oracle/poses",
        "night_clahe/global/poses",
        "night_clahe/oracle/poses",
    ]
    assert files["night_as_is/global/poses"].count("\n") == 3
    for key, text in files.items():
        (tmp_path / "poses.txt").write_text(text)
        _, summary = evaluate_poses(tmp_path / "poses.txt", frames, name_column="frame_id")
        name = {"night_as_is": "night as is", "night_clahe": "night → clahe"}[key.split("/")[0]]
        g = per_frame[(per_frame["input"] == name) & (per_frame["retrieval"] == key.split("/")[1])]
        expected = share_within(g["translation_error_m"], g["rotation_error_deg"])
        assert {k: summary[k] for k in expected} == expected
        assert summary["missing"] == int((g["status"] != "localized").sum())
    with pytest.raises(ValueError, match="inputs 'a b' and 'a-b' share the folder 'a_b'"):
        submission_files(per_frame.replace({"input": {"night as is": "a b", "night → clahe": "a-b"}}))
