import numpy as np
import pandas as pd
import pytest
import torch
from kedro_datasets.partitions import PartitionedDataset
from matplotlib.figure import Figure
from tests.support import stage_plan_running_all

from night_pipeline.localization.errors import pose_errors
from night_pipeline.pipelines.localization.nodes import (
    compute_saliency,
    evaluate_poses,
    plot_pose_errors,
    predict_baseline_poses,
    predict_test_poses,
    select_pose_frames,
    train_pose_models_mt,
    train_pose_models_ut,
)

PLAN = stage_plan_running_all()

COMBINATIONS = {"UT/UT", "UT/MT", "MT/UT", "MT/MT"}


@pytest.fixture(scope="module")
def frames(toy, params):
    return select_pose_frames(toy["frame_index"], toy["mask_stats"], PLAN, params)


@pytest.fixture(scope="module")
def models(toy, params, frames):
    ut = train_pose_models_ut(frames, toy["masks"], toy["channel_statistics"], params, params["image_root"])
    mt = train_pose_models_mt(frames, toy["masks"], toy["channel_statistics"], params, params["image_root"])
    return ut, mt


@pytest.fixture(scope="module")
def predictions(toy, params, frames, models):
    return predict_test_poses(
        *models, frames, toy["masks"], toy["channel_statistics"], params, params["image_root"]
    )


@pytest.fixture(scope="module")
def evaluated(params, frames, predictions):
    return evaluate_poses(
        predictions, predict_baseline_poses(frames, params["baselines"], params["image_root"]), frames, params
    )


def test_select_pose_frames(toy, params, frames):
    assert frames.groupby("role")["traversal"].unique().map(sorted).to_dict() == {
        "train": ["day_1"],
        "test": ["day_2", "night_1"],
    }
    assert frames["frame_masked_fraction"].between(0, 1).all()
    with pytest.raises(ValueError, match="not in frame_index"):
        select_pose_frames(
            toy["frame_index"], toy["mask_stats"], PLAN, {**params, "test_traversals": ["night_9"]}
        )
    with pytest.raises(ValueError, match="both train and test"):
        select_pose_frames(
            toy["frame_index"], toy["mask_stats"], PLAN, {**params, "test_traversals": ["day_1"]}
        )
    with pytest.raises(ValueError, match="no entry in mask_stats"):
        select_pose_frames(toy["frame_index"], toy["mask_stats"].iloc[2:], PLAN, params)


def test_training_nodes_give_one_model_per_backbone(params, models, toy):
    ut, mt = ({k: v() for k, v in m.items()} for m in models)
    assert set(ut) == set(mt) == {"resnet18"}
    for tag, model in (("UT", ut["resnet18"]), ("MT", mt["resnet18"])):
        assert not model.training
        meta = model.night_pipeline_metadata
        assert meta["train_masking"] == tag and len(meta["history"]) == 1
        assert (toy["root"] / "checkpoints" / f"resnet18_{tag}" / "last.pt").exists()
    # trained on different inputs, so different weights
    assert not torch.equal(ut["resnet18"].out.weight, mt["resnet18"].out.weight)


def test_models_round_trip_through_the_catalog_dataset(tmp_path, models, frames, toy, params):
    ds = PartitionedDataset(
        path=str(tmp_path / "UT"),
        dataset="night_pipeline.datasets.torch_model_dataset.TorchModelDataset",
        filename_suffix=".pt",
    )
    ds.save(models[0])
    loaded = {k: v() for k, v in ds.load().items()}
    a = predict_test_poses(
        models[0], {}, frames, toy["masks"], toy["channel_statistics"], params, params["image_root"]
    )
    b = predict_test_poses(
        loaded, {}, frames, toy["masks"], toy["channel_statistics"], params, params["image_root"]
    )
    np.testing.assert_allclose(
        a.filter(like="pred_").to_numpy(), b.filter(like="pred_").to_numpy(), atol=1e-5
    )


def test_predict_test_poses_covers_the_four_combinations(predictions, frames):
    n_test = int((frames["role"] == "test").sum())
    assert len(predictions) == 4 * n_test
    combos = set(predictions["train_masking"] + "/" + predictions["test_masking"])
    assert combos == COMBINATIONS
    # the masked fraction is measured on the input crop, the same whether or not it is masked
    frac = predictions.pivot_table(index="frame_id", columns="test_masking", values="masked_fraction")
    np.testing.assert_allclose(frac["UT"], frac["MT"])
    assert (frac["UT"] > 0).any() and (frac["UT"] == 0).any()
    q = predictions[["pred_qw", "pred_qx", "pred_qy", "pred_qz"]].to_numpy()
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, rtol=1e-6)


def test_baselines_node(frames, params):
    base = predict_baseline_poses(frames, params["baselines"], params["image_root"])
    mean = base[base["method"] == "mean pose"]
    train = frames[frames["role"] == "train"]
    np.testing.assert_allclose(mean["pred_x"], train["x"].mean())
    nn_day = base[(base["method"] == "nearest neighbour") & (base["traversal"] == "day_2")]
    assert (nn_day["neighbour_frame_id"].str[-3:].to_numpy() == nn_day["frame_id"].str[-3:].to_numpy()).all()


def test_evaluate_poses_table_and_bins(evaluated, predictions, frames):
    errors, table, by_bin = evaluated
    assert set(table["test_traversal"]) == {"day_2", "night_1"}
    day = table[table["test_traversal"] == "day_2"]
    assert set(day["combination"]) == COMBINATIONS | {"mean pose", "nearest neighbour"}
    for stat in ("median", "mean"):
        for err in ("translation_m", "rotation_deg"):
            col = f"{stat}_{err}"
            assert (table[f"{col}_lo"] <= table[col] + 1e-9).all() and (
                table[col] <= table[f"{col}_hi"] + 1e-9
            ).all()
    assert {"within_0.25m_2deg", "within_5m_10deg"} <= set(table.columns)
    # per-frame errors agree with the error functions
    row = errors[errors["method"] == "regressor"].iloc[0]
    truth = frames.set_index("frame_id").loc[row["frame_id"], ["x", "y", "z", "qw", "qx", "qy", "qz"]]
    t, r = pose_errors(row.filter(like="pred_").to_numpy(float)[None], truth.to_numpy(float)[None])
    assert row["translation_error_m"] == pytest.approx(t[0]) and row["rotation_error_deg"] == pytest.approx(
        r[0]
    )
    assert set(by_bin["fraction_bin"]) == {"0-5%", "5-15%", "15-35%", ">35%"}
    reg = by_bin[(by_bin["method"] == "regressor") & (by_bin["test_traversal"] == "day_2")]
    assert reg.groupby("label")["frames"].sum().eq(int((frames["traversal"] == "day_2").sum())).all()


def test_plot_pose_errors(evaluated, params):
    errors, _, by_bin = evaluated
    figures = plot_pose_errors(errors, by_bin, params)
    assert set(figures) == {
        f"{k}_{t}.png" for k in ("cdf", "box", "masked_fraction") for t in ("day_2", "night_1")
    }
    assert all(isinstance(f, Figure) for f in figures.values())


def test_compute_saliency(models, frames, toy, params):
    figures, report = compute_saliency(
        *models,
        frames,
        toy["masks"],
        toy["channel_statistics"],
        params,
        params["saliency"],
        params["image_root"],
    )
    assert len(figures) == 2 and all(k.startswith("day_2_") for k in figures)
    assert len(report["maps"]) == 4  # UT and MT model, position and rotation, one frame
    assert {m["target"] for m in report["maps"]} == {"position", "rotation"}
    assert all(np.isfinite(m["convergence_delta_abs_mean"]) for m in report["maps"])
    assert pd.DataFrame(report["maps"])["train_masking"].tolist().count("MT") == 2
