"""Benchmark layouts: a fixture in exactly Aachen Day-Night v1.1's layout made from the synthetic
drive reads back to its frames' poses and intrinsics; RobotCar Seasons' NVM layout; the raw
layout's tables and the catalog dataset that gives them to ingestion."""

from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from kedro.config import OmegaConfigLoader
from tests.conftest import PROJECT_ROOT, load_parameters
from tests.support import run_session

from night_pipeline.datasets.benchmark_dataset import BenchmarkDataset
from night_pipeline.formats.benchmark_layout import (
    LAYOUTS,
    names_match,
    raw_tables,
    read_benchmark,
    write_aachen_fixture,
)
from night_pipeline.formats.poses_file import evaluate_poses, read_poses, world_to_camera, write_poses
from night_pipeline.frames import read_frame
from night_pipeline.geometry import Intrinsics
from night_pipeline.mapping.evaluate import POSE
from night_pipeline.mapping.features import extract
from night_pipeline.mapping.localize import localize, retrieve
from night_pipeline.mapping.sfm_map import SfMMap, build_map
from night_pipeline.pairing.retrieval import global_descriptor
from night_pipeline.pipelines.synthetic.nodes import (
    build_synthetic_world,
    describe_cameras,
    plan_synthetic_traversals,
    render_synthetic_frames,
    validate_synthetic_parameters,
)
from night_pipeline.settings import CONFIG_LOADER_ARGS


@pytest.fixture(scope="module")
def drive(tmp_path_factory, test_parameters):
    """The test profile's drive, day_1, day_2 and night_1 (the frames as the raw layout holds them)."""
    params = copy.deepcopy(test_parameters["synthetic"])
    params["raw_root"] = str(tmp_path_factory.mktemp("bench_drive") / "raw")
    params["traversals"] = [t for t in params["traversals"] if t["name"] in ("day_1", "day_2", "night_1")]
    spec = validate_synthetic_parameters(params)
    world = build_synthetic_world(spec)
    _, metadata, _, _ = render_synthetic_frames(spec, world, plan_synthetic_traversals(spec, world))
    tables = {t: m.rename(columns={"file": "path"}) for t, m in metadata.items()}
    return Path(params["raw_root"]), tables, describe_cameras(params)


@pytest.fixture(scope="module")
def aachen(drive, tmp_path_factory):
    root, tables, cameras = drive
    base = tmp_path_factory.mktemp("aachen_fixture")
    bench = write_aachen_fixture(
        base / "aachen_v1.1",
        root,
        {"db": tables["day_1"], "night": tables["night_1"], "day": tables["day_2"]},
        cameras,
        base / "truth",
    )
    return base, bench


def test_the_fixture_is_in_exactly_aachens_layout(aachen, drive):
    base, _ = aachen
    _, tables, _ = drive
    root = base / "aachen_v1.1"
    files = sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file())
    day = [f"images/images_upright/db/{f}.png" for f in tables["day_1"]["frame_id"]]
    night = [f"images/images_upright/query/night/nexus5x/{f}.png" for f in tables["night_1"]["frame_id"]]
    night += [f"images/images_upright/query/day/milestone/{f}.png" for f in tables["day_2"]["frame_id"]]
    model = [f"3D-models/aachen_v_1_1/{n}.bin" for n in ("cameras", "images", "points3D")]
    lists = [
        "3D-models/aachen_v_1_1/database_intrinsics_v1_1.txt",
        "queries/night_time_queries_with_intrinsics.txt",
        "queries/day_time_queries_with_intrinsics.txt",
    ]
    assert files == sorted(day + night + model + lists)
    # the truth aside, one submission file per query set
    assert sorted(p.name for p in (base / "truth").iterdir()) == [
        "day_time_queries_poses.txt",
        "night_time_queries_poses.txt",
    ]
    first = (root / lists[1]).read_text().splitlines()[0].split()
    assert first[:4] == ["query/night/nexus5x/night_1_00000.png", "PINHOLE", "160", "128"]


def test_the_fixtures_poses_and_intrinsics_read_back_exactly(aachen, drive):
    _, bench = aachen
    _, tables, cameras = drive
    day, night = tables["day_1"], tables["night_1"]
    poses = bench.poses.set_index("name")
    assert list(poses.index) == [f"db/{f}.png" for f in day["frame_id"]]
    np.testing.assert_allclose(poses[POSE].to_numpy(float), day[POSE].to_numpy(float), rtol=0, atol=1e-9)
    cam = {k: (float(v) if k not in ("model", "width", "height") else v) for k, v in cameras["cam0"].items()}
    assert bench.cameras == {"1": cam}
    assert list(bench.queries) == ["night", "day"]
    queries = bench.queries["night"]
    assert list(queries) == [f"query/night/nexus5x/{f}.png" for f in night["frame_id"]]
    assert list(bench.queries["day"]) == [f"query/day/milestone/{f}.png" for f in tables["day_2"]["frame_id"]]
    assert all(entry == cam for entry in [*queries.values(), *bench.queries["day"].values()])
    # the truth kept aside: the submission file's world -> camera poses of the night frames
    truth_file = aachen[0] / "truth" / "night_time_queries_poses.txt"
    truth = read_poses(truth_file)
    assert list(truth["name"]) == [f"{f}.png" for f in night["frame_id"]]
    np.testing.assert_allclose(truth[POSE].to_numpy(float), night[POSE].to_numpy(float), rtol=0, atol=1e-9)
    # the file itself holds world -> camera (qw qx qy qz tx ty tz), as the benchmark's server takes it
    lines = [line.split() for line in truth_file.read_text().splitlines()]
    got = np.array([[float(v) for v in fields[1:]] for fields in lines])
    np.testing.assert_allclose(got, world_to_camera(night[POSE].to_numpy(float)), rtol=0, atol=1e-9)


def test_the_raw_layout_tables_of_the_fixture(aachen, drive):
    base, bench = aachen
    _, tables, _ = drive
    traversals, metadata, cameras = raw_tables(bench)
    assert traversals[["traversal", "condition"]].values.tolist() == [
        ["db", "day"],
        ["night", "night"],
        ["day", "day"],
    ]
    db, night = metadata["db"], metadata["night"]
    assert list(db["frame_id"]) == [f"db__{f}" for f in tables["day_1"]["frame_id"]]
    assert all((base / "aachen_v1.1" / f).is_file() for f in [*db["file"], *night["file"]])
    np.testing.assert_allclose(db[POSE].to_numpy(float), tables["day_1"][POSE].to_numpy(float), atol=1e-9)
    assert night[POSE].isna().all().all()  # the queries' truth is not in the layout
    assert set(db["camera"]) == {"db_1"} and set(night["camera"]) == {"night_1"}
    assert cameras["db_1"] == cameras["night_1"] == bench.cameras["1"]
    # submission names: the file name alone, as Aachen's server takes them
    assert names_match(bench, list(night["frame_id"]))[night["frame_id"].iloc[0]] == "night_1_00000.png"
    # the catalog dataset gives ingestion the same tables
    ds = BenchmarkDataset(str(base / "aachen_v1.1"), "aachen_v1_1", "metadata", ["night"])
    pd.testing.assert_frame_equal(ds.load()["db"], db)
    assert ds.exists() and not BenchmarkDataset(str(base), "aachen_v1_1", "cameras").exists()


S = np.sqrt(0.5)
ROBOTCAR_NVM = f"""NVM_V3

3
overcast-reference/rear/1417178903018872.jpg 400 {S} 0 0 {S} 1 2 3 0 0
overcast-reference/left/1417178903018873.jpg 400 1 0 0 0 -4 0 0.5 0 0
night/rear/1418235223450115.jpg 400 1 0 0 0 -4 0 0.7 0 0

0

0
"""


def test_robotcar_seasons_reads_the_nvm_with_its_cameras_intrinsics(tmp_path):
    root = tmp_path / "RobotCar-Seasons"
    (root / "3D-models" / "all-merged").mkdir(parents=True)
    (root / "3D-models" / "all-merged" / "all.nvm").write_text(ROBOTCAR_NVM)
    (root / "intrinsics").mkdir()
    for side, fx in (("left", 400.0), ("rear", 401.5), ("right", 402.0)):
        (root / "intrinsics" / f"{side}_intrinsics.txt").write_text(
            f"fx {fx}\nfy {fx + 1}\ncx 508.2\ncy 498.9\nk1 0\n"
        )
    (root / "queries").mkdir()
    (root / "queries" / "night_queries_with_intrinsics.txt").write_text(
        "night/rear/1418235223450115.jpg PINHOLE 1024 1024 401.5 402.5 508.2 498.9\n"
    )
    bench = read_benchmark(root, "robotcar_seasons", ["night"])
    # the reference traversal is overcast-reference; a query the merged model holds is left out
    assert sorted(bench.poses["name"]) == [
        "overcast-reference/left/1417178903018873.jpg",
        "overcast-reference/rear/1417178903018872.jpg",
    ]
    rear = bench.poses.set_index("name").loc["overcast-reference/rear/1417178903018872.jpg"]
    assert rear["camera"] == "rear"
    np.testing.assert_allclose(rear[["x", "y", "z"]].to_numpy(float), [1, 2, 3])
    # NVM's quaternion is R_cw (a quarter turn about z): the table holds its conjugate
    np.testing.assert_allclose(rear[["qw", "qx", "qy", "qz"]].to_numpy(float), [S, 0, 0, -S], atol=1e-12)
    assert bench.cameras["rear"] == {"model": "PINHOLE", "width": 1024, "height": 1024,
                                     "fx": 401.5, "fy": 402.5, "cx": 508.2, "cy": 498.9}  # fmt: skip
    assert bench.submission_name("night/rear/1418235223450115.jpg") == "rear/1418235223450115.jpg"
    traversals, metadata, cameras = raw_tables(bench)
    assert set(metadata["db"]["camera"]) == {"db_left", "db_rear"}
    assert metadata["db"]["file"].iloc[0] == "images/overcast-reference/left/1417178903018873.jpg"
    assert LAYOUTS["robotcar_seasons"].query_lists["night"] == "queries/night_queries_with_intrinsics.txt"
    with pytest.raises(ValueError, match="query set 'rain' has no list"):
        read_benchmark(root, "robotcar_seasons", ["rain"])


@pytest.mark.parametrize("env", ["aachen_v1_1", "robotcar_seasons"])
def test_the_benchmark_profiles_read_their_layout(env):
    params = load_parameters(env)
    assert params["mapping"]["traversal"] == "db"
    day = ["day"] if env == "aachen_v1_1" else []
    assert params["map_localization"]["run"]["queries"]["day_traversals"] == day
    args = {k: v for k, v in CONFIG_LOADER_ARGS.items() if k != "default_run_env"}
    catalog = OmegaConfigLoader(conf_source=str(PROJECT_ROOT / "conf"), env=env, **args)["catalog"]
    for name, part in (
        ("raw_traversals", "traversals"),
        ("raw_metadata", "metadata"),
        ("raw_cameras", "cameras"),
    ):
        entry = catalog[name]
        assert entry["type"] == "night_pipeline.datasets.benchmark_dataset.BenchmarkDataset"
        sets = ["night", "day"] if env == "aachen_v1_1" else ["night"]
        assert (entry["layout"], entry["part"], entry["query_sets"]) == (env, part, sets)


@pytest.fixture(scope="module")
def aachen_index(aachen, tmp_path_factory) -> pd.DataFrame:
    """``kedro run --env aachen_v1_1 --pipeline ingestion`` on the fixture (a temporary copy of the
    project whose profile's raw_root is the fixture): the frame index."""
    base, _ = aachen
    tmp_path = tmp_path_factory.mktemp("aachen_run")
    project = tmp_path / "project"
    (project / "src").mkdir(parents=True)
    for name in ("pyproject.toml", ".telemetry"):
        shutil.copy(PROJECT_ROOT / name, project)
    shutil.copytree(PROJECT_ROOT / "conf", project / "conf", ignore=shutil.ignore_patterns("local"))
    (project / "conf" / "local").mkdir()
    (project / "conf" / "aachen_v1_1" / "globals.yml").write_text(
        f"data_root: {tmp_path / 'data'}\nraw_root: {base / 'aachen_v1.1'}\n"
    )
    run_session(project, "aachen_v1_1", ["ingestion"])
    return pd.read_parquet(tmp_path / "data" / "02_intermediate" / "frame_index.parquet")


def test_kedro_ingests_the_aachen_fixture_through_the_profile(aachen_index, drive):
    """The frame index holds the day frames at their poses and the night queries with their
    camera and no pose."""
    _, tables, _ = drive
    index = aachen_index
    db = index[index["traversal"] == "db"].sort_values("frame_id")
    night = index[index["traversal"] == "night"].sort_values("frame_id")
    assert list(db["frame_id"]) == [f"db__{f}" for f in tables["day_1"]["frame_id"]]
    np.testing.assert_allclose(db[POSE].to_numpy(float), tables["day_1"][POSE].to_numpy(float), atol=1e-9)
    assert set(db["condition"]) == {"day"} and set(night["condition"]) == {"night"}
    assert len(night) == len(tables["night_1"]) and night[POSE].isna().all().all()
    assert set(night["camera"]) == {"night_1"}


def _localize_night(frames: pd.DataFrame, night: pd.DataFrame, root: Path, camera: dict, out: Path):
    """The map of ``frames`` (mapping.sfm_map) and the pose of each ``night`` frame against it (global
    retrieval: no GPS, no truth), as a camera -> world table by frame_id (NaN: not localized)."""
    intrinsics = Intrinsics(*(camera[k] for k in ("width", "height", "fx", "fy", "cx", "cy")))
    build_map(frames, root, intrinsics, out, features="sift", min_points=20, progress=False, name="db")
    sfm = SfMMap(out)
    rows = []
    for fid, rel in zip(night["frame_id"], night["path"], strict=True):
        image = read_frame(root / rel)
        found = retrieve(sfm, global_descriptor(image, **sfm.info["retrieval"]), 5)
        res = localize(extract(image, sfm.info["features"]), sfm, found, max_error_px=8.0, min_matches=8,
                       min_inliers=8)  # fmt: skip
        rows.append({"frame_id": fid, **dict(zip(POSE, res.pose, strict=True))})
    return pd.DataFrame(rows)


@pytest.mark.parametrize("case", [("day", "day_2"), ("night", "night_1")])
def test_the_fixtures_submission_scores_as_the_raw_layout_run(aachen, aachen_index, drive, tmp_path, case):
    """The same frames localized from the raw layout (scored against its metadata's poses) and
    from the Aachen layout (the submission file, named as Aachen's server names queries, scored
    against the truth kept aside) give the same shares."""
    query_set, traversal = case
    base, bench = aachen
    root, tables, cameras = drive
    raw = _localize_night(tables["day_1"], tables[traversal], root, cameras["cam0"], tmp_path / "raw_map")
    raw = raw.rename(columns={"frame_id": "name"})
    _, raw_summary = evaluate_poses(raw, tables[traversal], name_column="frame_id")

    index = aachen_index.sort_values("frame_id")
    _, _, bench_cameras = raw_tables(bench)
    db, queries = index[index["traversal"] == "db"], index[index["traversal"] == query_set]
    predicted = _localize_night(db, queries, base / "aachen_v1.1", bench_cameras["db_1"], tmp_path / "db_map")
    names = names_match(bench, list(queries["frame_id"]))
    submission = tmp_path / "aachen_v1_1" / query_set / "poses.txt"
    submission.parent.mkdir(parents=True)
    written = write_poses(submission, predicted.assign(name=predicted["frame_id"].map(names)))
    _, summary = evaluate_poses(submission, base / "truth" / f"{query_set}_time_queries_poses.txt")
    assert summary["queries"] == raw_summary["queries"] == len(tables[traversal]) and summary["unknown"] == 0
    assert written == summary["localized"] == raw_summary["localized"]
    shares = [k for k in summary if k.startswith("within")]
    assert len(shares) == 3
    # measured: day_2 20 of 29 localized, shares 0.586 / 0.655 / 0.690 in both runs; night_1 none
    # (SIFT on 160 x 128 night frames against a day map: the project's premise), 0 in both
    if query_set == "day":
        assert summary["localized"] >= 15 and summary[shares[0]] > 0.5
    for key in shares:
        assert abs(summary[key] - raw_summary[key]) <= 0.01, (key, summary[key], raw_summary[key])


def test_the_fixture_command_writes_the_same_layout_from_a_raw_layout(aachen, drive, tmp_path, capsys):
    from night_pipeline.formats.benchmark_layout import main

    base, bench = aachen
    root, tables, cameras = drive
    raw = tmp_path / "raw"
    for trav in ("day_1", "day_2", "night_1"):  # the raw layout's tables beside links to its frames
        (raw / trav).mkdir(parents=True)
        tables[trav].rename(columns={"path": "file"}).to_csv(raw / trav / "metadata.csv", index=False)
        (raw / trav / "cam0").symlink_to(root / trav / "cam0")
    (raw / "cameras.json").write_text(
        json.dumps({"cam0": {k: v if isinstance(v, str) else float(v) for k, v in cameras["cam0"].items()}})
    )
    assert main([str(raw), str(tmp_path / "aachen"), str(tmp_path / "truth"), "--day", "day_2"]) == 0
    again = read_benchmark(tmp_path / "aachen", "aachen_v1_1", ["night", "day"])
    pd.testing.assert_frame_equal(again.poses, bench.poses, check_exact=False, atol=1e-12, rtol=0)
    assert again.queries == bench.queries
    for name in ("night_time_queries_poses.txt", "day_time_queries_poses.txt"):
        assert (tmp_path / "truth" / name).read_text() == (base / "truth" / name).read_text()
    assert "31 database images" in capsys.readouterr().out
