"""The whole default pipeline, run through a KedroSession on the test profile.

The project (pyproject.toml and conf/) is copied into a temporary folder so the run writes
its data there and never touches the checkout's data/.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pandas as pd
import pytest
from kedro.framework.session import KedroSession
from kedro.framework.startup import bootstrap_project

from night_pipeline.pipeline_registry import register_pipelines
from night_pipeline.runners import IncrementalRunner

PROJECT_ROOT = Path(__file__).resolve().parents[1]


def _run_default(project: Path, runner: IncrementalRunner) -> None:
    cwd = os.getcwd()
    os.chdir(project)  # as `kedro run` does: relative paths start at the project root
    try:
        with KedroSession.create(project_path=project, env="test") as session:
            session.run(pipeline_names=["__default__"], runner=runner)
    finally:
        os.chdir(cwd)


@pytest.fixture(scope="module")
def test_run(tmp_path_factory):
    project = tmp_path_factory.mktemp("project")
    shutil.copy(PROJECT_ROOT / "pyproject.toml", project)
    shutil.copy(PROJECT_ROOT / ".telemetry", project)
    shutil.copytree(PROJECT_ROOT / "conf", project / "conf",
                    ignore=shutil.ignore_patterns("local"))
    (project / "conf" / "local").mkdir()
    (project / "src").mkdir()  # the package itself is imported from the installed project
    bootstrap_project(project)
    _run_default(project, IncrementalRunner())  # `kedro run`'s runner; nothing recorded yet: runs all
    return project


def test_default_pipeline_runs_every_node_and_ends_in_the_report(test_run):
    default_nodes = {n.name for n in register_pipelines()["__default__"].nodes}
    timings = pd.read_csv(test_run / "data" / "test" / "08_reporting" / "run_timings.csv")
    # the tiny drive: under unseen places one test sign has a day_2 patch, and a chance floor needs two
    control = {"unseen_places.score_patches_against_control_day",
               "unseen_places.summarise_control_day_scores"}
    assert set(timings.loc[timings["status"] == "left_out", "node"]) == {min(control)}
    assert set(timings.loc[timings["status"] == "run", "node"]) == default_nodes - control
    page = (test_run / "data" / "test" / "08_reporting" / "report.html").read_text()
    for title in ("Ingestion", "Pairing", "Annotation", "Segmentation", "Masking", "Patches", "Translation",
                  "Matching", "Localization", "Map localization"):
        assert f"<h2>{title}</h2>" in page
    for protocol in ("unseen_places", "known_map"):
        patches = pd.read_parquet(test_run / "data/test/05_model_input" / protocol / "patches.parquet")
        assert {"train", "test"} <= set(patches["split"]), "the GAN trains and is scored on aligned pairs"
    table = pd.read_csv(test_run / "data" / "test" / "08_reporting" / "matching_table.csv")
    for protocol in ("unseen_places", "known_map"):
        rows = table[table["protocol"] == protocol]
        assert {"night_input", "patch_pix2pix", "global_pix2pix", "todaygan"} <= set(rows["method"]), protocol
    assert (table["patches"] > 0).all()


def test_the_known_map_fits_on_one_night_drive_and_tests_on_another_at_the_same_signs(test_run):
    data = test_run / "data" / "test"
    known = pd.read_parquet(data / "05_model_input" / "known_map" / "patches.parquet")
    traversal = known["night_frame_id"].str.rsplit("_", n=1).str[0]
    assert set(traversal[known["split"] == "train"]) == {"night_1"}
    assert set(traversal[known["split"] == "test"]) == {"night_2"}, "no night_2 frame is fitted on"
    train_signs = set(known.loc[known["split"] == "train", "object_id"])
    assert set(known.loc[known["split"] == "test", "object_id"]) & train_signs, "the map's signs, revisited"
    assert (known[known["split"] == "test"].groupby("object_id").size() <= 4).all(), "test_patches_per_sign"
    unseen = pd.read_parquet(data / "05_model_input" / "unseen_places" / "patches.parquet")
    assert not set(unseen.loc[unseen["split"] == "test", "object_id"]) & set(
        unseen.loc[unseen["split"] == "train", "object_id"]), "unseen places: no test sign was fitted on"
    converted = list((data / "07_model_output" / "known_map" / "converted_frames").rglob("*.png"))
    assert converted and all(p.name.startswith("night_2") for p in converted), "only the test drive converted"
    night = pd.read_csv(data / "08_reporting" / "night_localization.csv")
    assert set(night.loc[night["protocol"] == "known_map", "night_traversal"]) == {"night_2"}
    assert set(night.loc[night["protocol"] == "unseen_places", "night_traversal"]) == {"night_1"}


def test_the_day_map_localizes_the_day_control_and_compares_every_night_input(test_run):
    """The synthetic truth makes the map's answer checkable: day_2 revisits day_1's places."""
    reporting = test_run / "data" / "test" / "08_reporting"
    report = json.loads((reporting / "map_report.json").read_text())
    assert report["traversal"] == "day_1" and report["registered_frames"] > 20 and report["points3D"] >= 50
    table = pd.read_csv(reporting / "map_localization.csv")
    assert set(table["protocol"]) == {"unseen_places", "known_map"}
    keys = ["features", "traversal", "retrieval", "input"]  # one map per feature configuration
    table = table[table["protocol"] == "unseen_places"].set_index(keys)
    for features in table.index.unique("features"):
        for retrieval in ("global", "oracle"):
            assert table.loc[(features, "day_2", retrieval, "day as is"), "within_0.5m_5deg"] >= 0.7, features
    errors = pd.read_parquet(test_run / "data" / "test" / "07_model_output" / "unseen_places"
                             / "map_localization_errors.parquet")
    day_control = errors[(errors["traversal"] == "day_2") & (errors["input"] == "day as is")]
    _each_retrieval_retrieves_what_its_name_says(test_run / "data" / "test", day_control)
    night = table.xs("night_1", level="traversal").reset_index()
    converted = pd.read_csv(reporting / "matching_table.csv")["method"]
    expected = {"night as is", "night as is, sift_dark", "night → clahe + patch_pix2pix signs"} | {
        f"night → {m}" for m in converted if m != "night_input"}
    assert expected <= set(night["input"])
    assert night.groupby("input")["frames"].nunique().eq(1).all() and night["frames"].nunique() == 1, \
        "every night input is scored on the same frames"


def _each_retrieval_retrieves_what_its_name_says(data: Path, rows: pd.DataFrame) -> None:
    """Both retrievals localize the day control, so its shares cannot tell them apart: recompute
    what each retrieved: global, the map frames of most similar descriptor of the frame (the map's
    own descriptor settings); oracle, the map frames nearest the frame's true centre."""
    import numpy as np

    from night_pipeline.frames import read_frame
    from night_pipeline.pairing.retrieval import global_descriptor, top_k

    maps = {p.parent.name: p.parent for p in (data / "06_models").rglob("retrieval.npy")}
    index = pd.read_parquet(data / "02_intermediate" / "frame_index.parquet").set_index("frame_id")
    assert set(rows["retrieval"]) >= {"global", "oracle"} and maps
    differ = 0
    keys = ["frame_id", "features"] if "features" in rows else ["frame_id"]
    for (fid, *on), by in rows.groupby(keys):
        got = dict(zip(by["retrieval"], by["retrieved"].str.split(), strict=True))
        folder = maps[on[0]] if on and len(maps) > 1 else next(iter(maps.values()))
        frames = pd.read_parquet(folder / "frames.parquet")
        k = len(got["oracle"])
        truth = index.loc[fid, ["x", "y", "z"]].to_numpy(float)
        distance = np.linalg.norm(frames[["x", "y", "z"]].to_numpy(float) - truth, axis=1)
        near = np.argsort(distance, kind="stable")
        assert got["oracle"] == frames["frame_id"].iloc[near[:k]].tolist(), fid
        info = json.loads((folder / "map.json").read_text())
        image = read_frame(data / "01_raw" / "synthetic_drive" / index.loc[fid, "path"])
        idx, _ = top_k(global_descriptor(image, **info["retrieval"]), np.load(folder / "retrieval.npy"), k)
        assert got["global"] == frames["frame_id"].iloc[idx].tolist(), fid
        differ += got["global"] != got["oracle"]
    assert differ > 0, "global and oracle retrieval retrieved the same frames for every day_2 frame"


def test_the_results_the_synthetic_truth_makes_checkable(test_run):
    """Known answers of the tiny drive: pairing finds the true day frame far more often than the
    nearest GPS fix; every method is scored; the regressor's night rows differ by input."""
    reporting = test_run / "data" / "test" / "08_reporting"
    truth = json.loads((reporting / "pairing_metrics.json").read_text())["truth"]
    assert truth["pipeline"]["evaluated"] > 20
    assert truth["pipeline"]["share"] >= 0.8 and truth["gps_baseline"]["share"] < 0.5
    table = pd.read_csv(reporting / "matching_table.csv")
    assert table["ransac_inliers"].notna().all() and (table["patches"] > 0).all()
    night = pd.read_csv(reporting / "night_localization.csv")
    night = night[night["protocol"] == "unseen_places"]
    assert night["input"].nunique() == len(night) // night["backbone"].nunique()
    assert night.groupby("backbone")["median_translation_m"].nunique().gt(1).all(), \
        "the converted inputs reach the model: their errors differ"


def test_a_second_default_run_skips_every_node(test_run):
    """Every artefact of the default pipeline can be fingerprinted, so nothing runs twice."""
    runner = IncrementalRunner()
    _run_default(test_run, runner)
    assert runner.last_plan.run == [], runner.last_plan.reasons
    assert set(runner.last_plan.left_out) == {  # remembered as left out, with its dependant
        "unseen_places.score_patches_against_control_day", "unseen_places.summarise_control_day_scores"}
    assert len(runner.last_plan.skip) + 2 == len(register_pipelines()["__default__"].nodes)


def test_the_localization_stage_in_two_worker_processes_remakes_every_artefact_byte_for_byte(test_run):
    """Nodes run side by side (``workers=2``) make exactly what the sequential run made: the pose
    models, their saliency, predictions and tables."""
    data = test_run / "data" / "test"

    def artefacts() -> dict[str, bytes]:
        return {str(p.relative_to(data)): p.read_bytes() for p in sorted(data.rglob("*"))
                if p.is_file() and not {".incremental", "checkpoints"} & set(p.parts)
                and p.name != "run_timings.csv"}

    sequential = artefacts()
    # the models train again, in the workers, rather than resume their finished checkpoints
    shutil.rmtree(data / "06_models" / "localization" / "checkpoints")
    runner = IncrementalRunner(force=True, workers=2)
    cwd = os.getcwd()
    os.chdir(test_run)
    try:
        with KedroSession.create(project_path=test_run, env="test") as session:
            session.run(pipeline_names=["localization"], runner=runner)
    finally:
        os.chdir(cwd)
    in_workers = {"train_pose_models_ut", "train_pose_models_mt", "compute_saliency", "predict_test_poses"}
    assert in_workers <= set(runner.node_reports)
    assert os.getpid() not in {r["pid"] for r in runner.node_reports.values()}
    again = artefacts()
    assert again.keys() == sequential.keys()
    assert [name for name in sequential if again[name] != sequential[name]] == []


def test_synthetic_drive_is_in_the_raw_layout(test_run):
    root = test_run / "data" / "test" / "01_raw" / "synthetic_drive"
    traversals = pd.read_csv(root / "traversals.csv")
    assert set(traversals["condition"]) == {"day", "night"}
    for trav in traversals["traversal"]:
        meta = pd.read_csv(root / trav / "metadata.csv")
        assert all((root / f).is_file() for f in meta["file"])
        coco = json.loads((root / trav / "instances_coco.json").read_text())
        assert len(coco["images"]) == len(meta)
    assert (root / "truth" / "nearest_day.csv").is_file()
    assert json.loads((root / "synthetic_manifest.json").read_text())["status"] == "complete"


def test_the_notebook_runs_headless_on_the_test_profiles_outputs(test_run, monkeypatch):
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(PROJECT_ROOT / "notebooks" / "explore_matching.ipynb", as_version=4)
    monkeypatch.setenv("NIGHT_PIPELINE_PROJECT", str(test_run))
    monkeypatch.setenv("NIGHT_PIPELINE_ENV", "test")
    NotebookClient(nb, timeout=300, kernel_name="python3").execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    table_html = "".join(o.get("data", {}).get("text/html", "") for o in code[1].outputs)
    assert "aligned_matches" in table_html and "patch_pix2pix" in table_html
    images = [o for c in code for o in c.outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 2, "the patch grid and the drawn matches are shown"


def _kedro(project: Path, *args: str) -> str:
    import subprocess
    import sys

    env = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"}
    done = subprocess.run([sys.executable, "-m", "kedro", *args], cwd=project, capture_output=True, text=True,
                          timeout=300, check=False, env=env)
    assert done.returncode == 0, f"kedro {' '.join(args)}:\n{done.stderr[-3000:]}"
    return done.stdout


def _statuses(project: Path) -> set[str]:
    timings = pd.read_csv(project / "data" / "test" / "08_reporting" / "run_timings.csv")
    return set(timings["status"])


def test_the_readme_commands_run_through_the_command_line(test_run):
    """Kedro loads the pipelines a command names selectively, by module name: every registered
    pipeline (composites included) and the README's node and tag filters must resolve that way.
    On the finished test run each command has nothing left to do, so it checks the CLI alone."""
    listed = _kedro(test_run, "registry", "list")
    names = sorted(register_pipelines())
    assert all(f"- {name}" in listed for name in names)
    # the paper's two extra models would train here: their pipeline is listed, not run
    described = _kedro(test_run, "registry", "describe", "paper")
    assert "dynamic.train_segmentation_model" in described and "semantic.predict_instances" in described
    filters = [["--pipelines", name] for name in names if name != "paper"] + [
        # the README's own examples (the first starts at a node reading in-memory data)
        ["--from-nodes", "render_synthetic_frames"], ["--to-nodes", "plan_synthetic_traversals"],
        ["--tags", "evaluation"], ["--from-nodes", "build_frame_index"],
        ["--pipeline", "from_ingestion", "--to-nodes", "split_frames_by_place"]]
    for args in filters:
        _kedro(test_run, "run", "--env", "test", *args)
        assert _statuses(test_run) == {"skipped"}, args


def test_the_known_map_curve_script_reproduces_the_pipelines_known_map_counts(test_run, tmp_path):
    """The study script cuts, fits and scores with the pipeline's public functions: at the
    profile's own recipe it must give the pipeline's known-map numbers for both day targets."""
    import subprocess
    import sys

    out = tmp_path / "curve.jsonl"
    env = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"}
    done = subprocess.run(
        [sys.executable, str(PROJECT_ROOT / "docs/results/quality/known_map_curve.py"),
         "--project", str(test_run), "--env", "test", "--out", str(out)],
        capture_output=True, text=True, timeout=600, check=False, env=env,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    (line,) = out.read_text().splitlines()
    result = json.loads(line)
    table = pd.read_csv(test_run / "data" / "test" / "08_reporting" / "matching_table.csv")
    known = table[table["protocol"] == "known_map"]
    patches = pd.read_parquet(test_run / "data/test/05_model_input/known_map/patches.parquet")
    assert result["train_pairs"] == int((patches["split"] == "train").sum()) > 0
    for target in ("map_day", "control_day"):
        rows = known[known["target"] == target].set_index("method")
        assert result[target]["test_pairs"] == int(rows["patches"].iloc[0])
        for method in ("night_input", "clahe", "patch_pix2pix"):
            assert result[target][method][0] == round(float(rows.loc[method, "aligned_matches"]), 2), method


def _profile_at_test_size(
    project: Path, profile: str, globals_yml: str, overrides: dict | None = None
) -> None:
    """``conf/<profile>`` of ``project`` at the test profile's sizes: each of conf/test's parameter
    files with the profile's own values of the same file merged over it, then ``overrides`` (by
    top-level key; the profile's catalog kept), so a run of the profile costs what a conf/test run
    costs."""
    import yaml
    from omegaconf import OmegaConf

    folder = project / "conf" / profile
    for test_file in sorted((PROJECT_ROOT / "conf" / "test").glob("parameters_*.yml")):
        merged = OmegaConf.load(test_file)
        own = folder / test_file.name
        if own.is_file():
            merged = OmegaConf.merge(merged, OmegaConf.load(own))
        for key, value in (overrides or {}).items():
            if key in merged:
                merged = OmegaConf.merge(merged, {key: value})
        own.write_text(yaml.safe_dump(OmegaConf.to_container(merged), sort_keys=False))
    (folder / "globals.yml").write_text(globals_yml)


def test_the_aachen_profile_writes_a_submission_scoring_as_the_raw_layout_run(test_run, tmp_path):
    """The test drive written in Aachen Day-Night v1.1's layout (the README's command: day_1 as the
    database with its reference model, night_1 and day_2 as queries with their intrinsics list,
    their truth kept aside), run end to end by `kedro run --env aachen_v1_1 --pipeline
    from_ingestion` (at the test profile's sizes): every query gets a pose or a failure, and the
    submission file of each input that converts without fitting, scored against the kept truth on
    the frames the raw-layout run queried, gives that run's shares within 0.01."""
    from tests.support import run_session

    from night_pipeline.formats.benchmark_layout import main as write_aachen
    from night_pipeline.formats.poses_file import evaluate_poses, read_poses

    raw = test_run / "data" / "test" / "01_raw" / "synthetic_drive"
    fixture, truth = tmp_path / "aachen_v1.1", tmp_path / "truth"
    # one camera per database image, as Aachen's own model has: the map holds each
    assert write_aachen([str(raw), str(fixture), str(truth), "--day", "day_2", "--camera-per-image"]) == 0
    project = tmp_path / "project"
    shutil.copytree(test_run, project, ignore=shutil.ignore_patterns("data", "local"))
    (project / "conf" / "local").mkdir()
    # CLAHE the one conversion: the learned ones fit on the data split, which differs without GPS,
    # so only the inputs that convert without fitting are compared below
    _profile_at_test_size(project, "aachen_v1_1", f"data_root: data/aachen\nraw_root: {fixture}\n",
                          {"translation": {"enabled": ["clahe"]}})
    run_session(project, "aachen_v1_1", ["from_ingestion"])
    data = project / "data" / "aachen"
    plan = json.loads((data / "08_reporting" / "stage_plan.json").read_text())
    assert plan["mapping"]["runs"] and not plan["segmentation"]["runs"], "a benchmark has no labels"
    for info in (data / "06_models" / "day_maps").glob("*/map.json"):  # a camera of each database image
        frames = pd.read_parquet(info.parent / "frames.parquet")
        cameras = json.loads(info.read_text())["cameras"]
        assert len(cameras) == len(frames) == frames["camera"].nunique() > 1, info

    errors_file = "07_model_output/unseen_places/map_localization_errors.parquet"
    raw_errors = pd.read_parquet(test_run / "data" / "test" / errors_file)
    raw_errors = raw_errors[raw_errors["retrieval"] == "global"]
    errors = pd.read_parquet(data / errors_file)
    assert set(errors["retrieval"]) == {"global"} and not errors["has_truth"].any()
    index = pd.read_parquet(data / "02_intermediate/frame_index.parquet")
    for query_set in ("night", "day"):  # every query of both lists, with every input
        by_input = errors[errors["traversal"] == query_set].groupby(["features", "input"])
        queried = by_input["frame_id"].nunique()
        assert (queried == (index["traversal"] == query_set).sum()).all() and len(queried), query_set
    poses = data / "08_reporting" / "unseen_places" / "poses"
    compared, day_shares = 0, []
    for query_set, traversal in (("night", "night_1"), ("day", "day_2")):
        kept = read_poses(truth / f"{query_set}_time_queries_poses.txt")
        raw_rows = raw_errors[raw_errors["traversal"] == traversal]
        for (features, name), rows in raw_rows.groupby(["features", "input"]):
            if name not in ("night as is", "night as is, sift_dark", "night → clahe", "day as is"):
                continue  # the learned conversions fit on the data split, which differs without GPS
            folder = name.lower().replace(" → ", "_").replace(", ", "_").replace(" ", "_")
            submission = read_poses(poses / features / folder / "global" / "poses.txt")
            on_frames = kept[kept["name"].isin([f"{f}.png" for f in rows["frame_id"]])]
            assert len(on_frames) == len(rows) > 0, (features, name)
            _, summary = evaluate_poses(submission[submission["name"].isin(on_frames["name"])], on_frames)
            for (m, d), key in zip(((0.25, 2.0), (0.5, 5.0), (5.0, 10.0)),
                                   [k for k in summary if k.startswith("within")], strict=True):
                within = (rows["translation_error_m"] <= m) & (rows["rotation_error_deg"] <= d)
                raw_share = float(within.mean())
                assert abs(summary[key] - raw_share) <= 0.01, (features, name, key, summary[key], raw_share)
            compared += 1
            day_shares += [summary[key]] if query_set == "day" else []
    # measured: equal to the last digit; day_2 at 0.8 (SIFT) and 1.0 (ALIKED) on its 10 test frames,
    # night_1's 9 test frames at 0 in both (the tiny drive's night defeats both maps)
    assert compared >= 6 and max(day_shares) > 0.5, (compared, day_shares)
