"""The map_localization nodes on the wall scene: day frames, near-black night frames, and
"converted" frames that are the true bright views — so each input's answer is known."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest

from night_pipeline.geometry import enu_to_geodetic
from night_pipeline.pipelines.map_localization.nodes import localize_on_map, summarise_map_localization


@pytest.fixture(scope="module")
def scene(wall_scene, wall, tmp_path_factory):
    root = wall_scene["root"]
    bright = wall.texture(0)
    day = wall.frame_table(root, bright, [0.5, 2.5, 4.5, 6.5], "day_2")
    night = wall.frame_table(root, (bright * 0.02).astype(np.uint8), [1.5, 3.5, 5.5], "night_1", "night")
    frame_index = pd.concat([wall_scene["frames"], day, night], ignore_index=True)
    # GPS fixes 0.3 m off the true centres (night_1_00002 has none: it fails GPS-prior retrieval)
    lat, lon = enu_to_geodetic(frame_index["x"] + 0.3, frame_index["y"], 48.0, 11.0)
    frame_index = frame_index.assign(
        latitude=lat, longitude=lon, gps_valid=frame_index["frame_id"] != "night_1_00002"
    )
    split = frame_index[["frame_id"]].assign(
        split="test", place_id=[f"P{int(x // 2)}" for x in frame_index["x"]]
    )
    converted = {}
    for r in night.itertuples(index=False):
        centre, rotation = wall.pose_at(r.x)
        converted[f"clahe/{r.frame_id}"] = wall.render(bright, centre, rotation)
        converted[f"patch_pix2pix/{r.frame_id}"] = lambda fid=r.frame_id: np.zeros((240, 320), np.uint8)
    # todaygan converted the first night frame only (as a patch method converts verified frames only)
    converted["todaygan/night_1_00000"] = converted["clahe/night_1_00000"]
    patches = pd.DataFrame(
        {
            "patch_id": [f"p{i}" for i in range(3)],
            "split": "test",
            "night_frame_id": night["frame_id"],
            "patch_x0": 10,
            "patch_y0": 20,
            "size": 32,
        }
    )
    converted_patches = {f"patch_pix2pix/p{i}": np.full((32, 32), 255, np.uint8) for i in range(3)}
    return {
        "root": root,
        "frame_index": frame_index,
        "split": split,
        "converted": converted,
        "patches": patches,
        "converted_patches": converted_patches,
    }


@pytest.fixture
def run_params(test_parameters, scene, wall):
    params = copy.deepcopy(test_parameters["map_localization"]["run"])
    params["raw_root"] = str(scene["root"])
    params["queries"]["baselines"] = {"sift_dark": {"base": "sift_dark", "max_keypoints": 1500}}
    params["localize"]["k"] = 3
    return params


@pytest.fixture
def per_frame(wall_map, scene, run_params):
    sfm, _ = wall_map
    return localize_on_map(
        {"sift": sfm},  # as the catalog's sfm_maps loads: configuration name -> map
        scene["frame_index"],
        scene["split"],
        scene["converted"],
        scene["converted_patches"],
        scene["patches"],
        run_params,
    )


def test_every_input_is_localized_from_its_own_pixels(per_frame):
    assert set(per_frame["features"]) == {"sift"}
    by_input = per_frame.groupby("input")
    assert set(by_input.groups) == {
        "day as is",
        "night as is",
        "night as is, sift_dark",
        "night → clahe",
        "night → patch_pix2pix",
        "night → todaygan",
        "night → clahe + patch_pix2pix signs",
    }
    todaygan = per_frame[per_frame["input"] == "night → todaygan"].set_index(["frame_id", "retrieval"])
    assert len(todaygan) == 3 * 3, "every night frame is a query of every input"
    assert (todaygan.drop(index="night_1_00000", level=0)["reason"] == "input_not_converted").all()
    assert (todaygan.loc["night_1_00000"].drop(index="gps_prior")["status"] == "localized").all()
    assert by_input.size().to_dict()["day as is"] == 4 * 3  # four frames, three retrievals
    ok = per_frame.assign(
        good=(per_frame["translation_error_m"] < 0.05) & (per_frame["rotation_error_deg"] < 0.5)
    )
    # night_1_00002 has no GPS fix: it fails GPS-prior retrieval (and only that), whatever the input
    no_fix = ok[(ok["retrieval"] == "gps_prior") & (ok["frame_id"] == "night_1_00002")]
    no_fix = no_fix[no_fix["input"] != "night → todaygan"]  # which has no image of it at all
    assert set(no_fix["reason"]) == {"no_gps_fix"} and len(no_fix) == 5
    ok = ok[(ok["retrieval"] != "gps_prior") | (ok["frame_id"] != "night_1_00002")]
    share = ok.groupby("input")["good"].mean()
    assert share["day as is"] == 1.0
    assert share["night → clahe"] == 1.0, "the converted frames, not the raw ones, are localized"
    assert share["night → clahe + patch_pix2pix signs"] == 1.0
    assert share["night as is"] == 0.0 and share["night → patch_pix2pix"] == 0.0
    failed = ok[ok["input"] == "night → patch_pix2pix"]
    assert (failed["status"] == "failed").all() and set(failed["reason"]) <= {
        "too_few_2d3d_matches",
        "too_few_inliers",
    }
    assert np.isinf(failed["translation_error_m"]).all()


def test_the_composite_pastes_the_converted_patches_into_the_clahe_frame(wall_map, scene, run_params):
    from night_pipeline.mapping.queries import QuerySources, build_queries, plan_queries

    sfm, _ = wall_map
    frames, inputs = plan_queries(
        scene["frame_index"], scene["split"], scene["converted"], sfm, **run_params["queries"]
    )
    (q,) = [
        q
        for q in build_queries(
            frames,
            inputs,
            QuerySources(scene["root"], scene["converted"], scene["converted_patches"], scene["patches"]),
        )
        if q.input.endswith("signs") and q.frame_id == "night_1_00001"
    ]
    clahe = scene["converted"]["clahe/night_1_00001"]
    assert (q.image[20:52, 10:42] == 255).all()
    outside = np.ones(clahe.shape, bool)
    outside[20:52, 10:42] = False
    assert np.array_equal(q.image[outside], clahe[outside])


def test_converted_frames_of_another_size_fail_before_any_work(wall_map, scene, run_params):
    from night_pipeline.mapping.queries import plan_queries

    sfm, _ = wall_map
    converted = dict(scene["converted"])
    converted["clahe/night_1_00000"] = np.zeros((120, 160), np.uint8)
    with pytest.raises(
        ValueError,
        match=r"converted frame clahe/night_1_00000 is 160x120 px, the map's camera "
        r"is 320x240 px",
    ):
        localize_on_map(
            sfm,
            scene["frame_index"],
            scene["split"],
            converted,
            scene["converted_patches"],
            scene["patches"],
            run_params,
        )
    params = copy.deepcopy(run_params)
    params["queries"]["methods"] = ["clahe", "global_pix2pix"]
    with pytest.raises(ValueError, match=r"methods names \['global_pix2pix'\], absent from converted_frames"):
        localize_on_map(
            sfm,
            scene["frame_index"],
            scene["split"],
            scene["converted"],
            scene["converted_patches"],
            scene["patches"],
            params,
        )
    params["queries"]["methods"] = ["clahe"]  # the composite's patches method filtered out
    with pytest.raises(ValueError, match=r"patches method 'patch_pix2pix' is left out by map_localization"):
        plan_queries(scene["frame_index"], scene["split"], scene["converted"], sfm, **params["queries"])


def test_the_stride_keeps_every_nth_query_frame_per_traversal(wall_map, scene, run_params):
    from night_pipeline.mapping.queries import plan_queries

    sfm, _ = wall_map
    q = copy.deepcopy(run_params["queries"])
    q["stride"] = 2
    frames, _ = plan_queries(scene["frame_index"], scene["split"], scene["converted"], sfm, **q)
    assert frames["frame_id"].tolist() == ["day_2_00000", "day_2_00002", "night_1_00000", "night_1_00002"]


def test_summary_compares_each_input_with_the_references_on_the_same_frames(per_frame, test_parameters):
    table, figure = summarise_map_localization(per_frame, test_parameters["map_localization"]["evaluation"])
    table = table.set_index(["retrieval", "input"])
    row = table.loc[("global", "night → clahe")]
    assert row["within_0.5m_5deg"] == 1.0 and row["frames"] == row["images"] == 3
    todaygan = table.loc[("oracle", "night → todaygan")]
    assert (todaygan["frames"], todaygan["images"], todaygan["failures_input_not_converted"]) == (3, 1, 2)
    assert table.loc[("gps_prior", "night → clahe"), "failures_no_gps_fix"] == 1
    assert row["vs_night_as_is_difference"] == 1.0 and row["vs_night_clahe_difference"] == 0.0
    assert table.loc[("global", "night as is"), "failures"] == 3
    assert table.loc[("oracle", "day as is"), "within_0.25m_2deg"] == 1.0
    assert len(figure.axes) == 2  # one panel per traversal


@pytest.fixture(scope="module")
def orb_map(wall_scene, wall, tmp_path_factory):
    from night_pipeline.mapping.sfm_map import SfMMap, build_map

    out = tmp_path_factory.mktemp("wall_orb_map") / "map"
    build_map(
        wall_scene["frames"],
        wall_scene["root"],
        wall.INTRINSICS,
        out,
        features={"base": "orb", "max_keypoints": 2000},
        min_points=100,
        progress=False,
        name="day_1",
    )
    return SfMMap(out)


def test_every_input_is_localized_against_every_map_with_the_maps_features(
    wall_map, orb_map, scene, run_params, tmp_path
):
    """A SIFT and an ORB map: each input is queried against both with the map's own features (the
    features column names the map); the SIFT baseline only against the SIFT map; one pose file
    per map, input and retrieval."""
    from night_pipeline.pipelines.map_localization.nodes import map_localization_poses

    sfm, _ = wall_map
    params = copy.deepcopy(run_params)
    params["queries"].update(methods=["clahe"], composites={})
    params["localize"]["retrievals"] = ["oracle"]
    per_frame = localize_on_map(
        {"sift": sfm, "orb": orb_map},
        scene["frame_index"],
        scene["split"],
        scene["converted"],
        scene["converted_patches"],
        scene["patches"],
        params,
    )
    rows = per_frame.groupby(["features", "input"]).size().to_dict()
    assert rows == {
        ("orb", "day as is"): 4,
        ("orb", "night as is"): 3,
        ("orb", "night → clahe"): 3,
        ("sift", "day as is"): 4,
        ("sift", "night as is"): 3,
        ("sift", "night as is, sift_dark"): 3,
        ("sift", "night → clahe"): 3,
    }
    good = (per_frame["translation_error_m"] < 0.05) & (per_frame["rotation_error_deg"] < 0.5)
    share = per_frame.assign(good=good).groupby(["features", "input"])["good"].mean()
    assert share[("orb", "day as is")] == share[("orb", "night → clahe")] == 1.0
    assert share[("sift", "night → clahe")] == 1.0
    # ORB keypoints, not SIFT's, were matched to the ORB map
    kp = per_frame[per_frame["input"] == "day as is"].pivot(
        index="frame_id", columns="features", values="keypoints"
    )
    assert (kp["orb"] != kp["sift"]).all()
    files = map_localization_poses(per_frame)
    named = [
        "orb/day_as_is/oracle/poses",
        "orb/night_as_is/oracle/poses",
        "orb/night_clahe/oracle/poses",
        "sift/day_as_is/oracle/poses",
        "sift/night_as_is/oracle/poses",
        "sift/night_as_is_sift_dark/oracle/poses",
        "sift/night_clahe/oracle/poses",
    ]
    assert sorted(files) == sorted(named + [f"{k}_with_fallback" for k in named])
    assert len(files["orb/day_as_is/oracle/poses"].splitlines()) == 4
    # the near-black night frames fail: no line in the plain file, hloc's fallback pose in the other
    lines = [line for line in files["sift/night_as_is/oracle/poses"].splitlines() if not line.startswith("#")]
    assert lines == []
    from night_pipeline.formats.poses_file import read_poses

    path = tmp_path / "fallback.txt"
    path.write_text(files["sift/night_as_is/oracle/poses_with_fallback"])
    fallback = read_poses(path).set_index("name")
    failed = per_frame[(per_frame["features"] == "sift") & (per_frame["input"] == "night as is")]
    assert sorted(fallback.index) == sorted(failed["frame_id"])
    top = failed.set_index("frame_id")["retrieved"].str.split().str[0]
    map_frames = sfm.frames.set_index("frame_id")
    for fid, first in top.items():
        assert fallback.loc[fid, ["x", "y", "z"]].to_numpy(float) == pytest.approx(
            map_frames.loc[first, ["x", "y", "z"]].to_numpy(float), abs=1e-6
        )


def test_the_reports_finding_names_the_map_of_the_best_input_and_its_own_as_is_share():
    from night_pipeline.reporting.summary import map_finding

    table = pd.DataFrame(
        {
            "features": ["sift", "sift", "aliked_lightglue", "aliked_lightglue"],
            "traversal": "night_1",
            "retrieval": "global",
            "input": ["night as is", "night → clahe", "night as is", "night → clahe"],
            "within_0.5m_5deg": [0.1, 0.5, 0.9, 0.8],
        }
    )
    assert map_finding(table) == (
        "Localized on the day map within (0.5 m, 5°), the best night input: "
        "night_1: night as is (aliked_lightglue) 0.90 (as is 0.90)."
    )
    best_clahe = table.assign(**{"within_0.5m_5deg": [0.1, 0.5, 0.2, 0.95]})
    assert map_finding(best_clahe).endswith("night_1: night → clahe (aliked_lightglue) 0.95 (as is 0.20).")


def test_a_benchmarks_queries_without_truth_or_patches_get_poses_named_as_its_server_names_them(
    wall_map, scene, run_params, per_frame
):
    """Queries as a benchmark gives them: no true pose, no GPS fix, no patches (no labels). Every
    query is still localized with global retrieval (the same poses as with truth), oracle
    retrieval refuses them by name, the table counts them without a share, the composite is left
    out, and the pose files name them as Aachen's (``<file>``) or RobotCar's server
    (``<camera>/<file>``) does."""
    from night_pipeline.mapping.evaluate import POSE
    from night_pipeline.pipelines.map_localization.nodes import map_localization_poses

    sfm, _ = wall_map
    index = scene["frame_index"].copy()
    night = index["condition"] == "night"
    index.loc[night, POSE] = np.nan
    index.loc[night, "gps_valid"] = False
    index["path"] = [f"images/query/{'night' if n else 'day'}/nexus5x/{p.split('/')[-1]}"
                     for p, n in zip(index["path"], night, strict=True)]
    # the frames themselves stay where they are: the raw root's files under their own paths
    errors = localize_on_map({"sift": sfm}, scene["frame_index"].assign(**{c: index[c] for c in POSE}),
                             scene["split"], scene["converted"], None, None, run_params)
    assert "night → clahe + patch_pix2pix signs" not in set(errors["input"]), "no patches: no composite"
    night_rows = errors[errors["traversal"] == "night_1"]
    assert not night_rows["has_truth"].any() and errors.loc[errors["traversal"] == "day_2", "has_truth"].all()
    oracle = night_rows[night_rows["retrieval"] == "oracle"]
    oracle = oracle[oracle["reason"] != "input_not_converted"]  # four inputs x 3 frames, todaygan's 1
    assert set(oracle["reason"]) == {"no_true_pose"} and (oracle["retrieved"] == "").all()
    assert len(oracle) == 4 * 3 + 1
    global_ = night_rows[night_rows["retrieval"] == "global"].set_index(["frame_id", "input"])
    with_truth = per_frame[per_frame["retrieval"] == "global"].set_index(["frame_id", "input"])
    clahe = global_.xs("night → clahe", level="input")
    assert (clahe["status"] == "localized").all() and clahe["translation_error_m"].isna().all()
    pred = [f"pred_{c}" for c in POSE]
    same = with_truth.xs("night → clahe", level="input").loc[clahe.index, pred]
    np.testing.assert_allclose(clahe[pred].to_numpy(float), same.to_numpy(float))

    evaluation = {"thresholds": [[0.25, 2.0]], "references": ["night as is"]}
    table, _ = summarise_map_localization(errors, evaluation)
    row = table.set_index(["retrieval", "input"]).loc[("global", "night → clahe")]
    assert (row["frames"], row["with_truth"], row["localized"], row["places"]) == (3, 0, 3, 0)
    assert np.isnan(row["within_0.25m_2deg"]) and np.isnan(row["median_translation_m"])
    day = table.set_index(["retrieval", "input"]).loc[("global", "day as is")]
    assert (day["with_truth"], day["within_0.25m_2deg"]) == (4, 1.0)

    files = map_localization_poses(errors, index, {"names": "aachen_v1_1"})
    lines = files["sift/night_clahe/global/poses"].splitlines()
    assert sorted(line.split()[0] for line in lines) == [f"night_1_0000{i}.png" for i in range(3)]
    files = map_localization_poses(errors, index, {"names": "robotcar_seasons"})
    assert files["sift/night_clahe/global/poses"].split()[0].startswith("nexus5x/night_1_0000")
    by_id = map_localization_poses(errors, index, {"names": None})
    assert by_id["sift/night_clahe/global/poses"].split()[0].startswith("night_1_0000")
