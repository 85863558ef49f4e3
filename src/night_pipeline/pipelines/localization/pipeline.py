"""The ``localization`` pipeline: pose regressors trained unmasked (UT) and masked (MT), tested
unmasked and masked on every test traversal, beside two baselines; tables, figures, saliency."""

from kedro.pipeline import Node, Pipeline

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

# narrow parameter inputs: a change to one block re-runs only the nodes that read it
REGRESSOR = ["params:localization.regressor", "params:localization.image_root"]
DATA = ["dynamic_masks", "channel_statistics", *REGRESSOR]


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                select_pose_frames,
                ["frame_index", "mask_stats", "stage_plan", "params:localization.frames"],
                "pose_frames",
                name="select_pose_frames",
            ),
            Node(train_pose_models_ut, ["pose_frames", *DATA], "pose_models_ut", name="train_pose_models_ut"),
            Node(train_pose_models_mt, ["pose_frames", *DATA], "pose_models_mt", name="train_pose_models_mt"),
            Node(
                predict_test_poses,
                ["pose_models_ut", "pose_models_mt", "pose_frames", *DATA],
                "pose_predictions",
                name="predict_test_poses",
            ),
            Node(
                predict_baseline_poses,
                ["pose_frames", "params:localization.baselines", "params:localization.image_root"],
                "pose_baseline_predictions",
                name="predict_baseline_poses",
            ),
            Node(
                evaluate_poses,
                [
                    "pose_predictions",
                    "pose_baseline_predictions",
                    "pose_frames",
                    "params:localization.evaluation",
                ],
                ["pose_errors", "pose_table", "pose_errors_by_masked_fraction"],
                name="evaluate_poses",
            ),
            Node(
                plot_pose_errors,
                ["pose_errors", "pose_errors_by_masked_fraction", "params:localization.evaluation"],
                "pose_error_figures@plot",
                name="plot_pose_errors",
            ),
            Node(
                compute_saliency,
                [
                    "pose_models_ut",
                    "pose_models_mt",
                    "pose_frames",
                    "dynamic_masks",
                    "channel_statistics",
                    "params:localization.regressor",
                    "params:localization.saliency",
                    "params:localization.image_root",
                ],
                ["saliency_figures@plot", "saliency_report"],
                name="compute_saliency",
            ),
        ],
        tags=["localization"],
    )
