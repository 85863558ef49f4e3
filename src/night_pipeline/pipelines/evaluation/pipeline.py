"""The ``evaluation`` pipeline: ORB matching of converted patches and frames against day truth."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.pipelines.evaluation.nodes import (
    plot_example_matches,
    plot_patch_grid,
    plot_verified_counts,
    score_frames,
    score_patches,
    summarise_frame_scores,
    summarise_patch_scores,
)


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                score_patches,
                ["converted_patches", "patch_pairs", "patches", "params:evaluation"],
                "patch_scores",
                name="score_patches",
            ),
            Node(
                summarise_patch_scores,
                ["patch_scores", "params:evaluation"],
                ["matching_table", "matching_table_md", "matching_verdict"],
                name="summarise_patch_scores",
            ),
            Node(
                score_frames,
                ["converted_frames", "frame_pairs", "frame_index", "params:evaluation"],
                "frame_scores",
                name="score_frames",
            ),
            Node(
                summarise_frame_scores,
                ["frame_scores", "params:evaluation"],
                "frame_matching_table",
                name="summarise_frame_scores",
            ),
            Node(
                plot_patch_grid,
                ["patch_scores", "converted_patches", "patch_pairs", "params:evaluation"],
                "patch_grid_figure@plot",
                name="plot_patch_grid",
            ),
            Node(
                plot_verified_counts,
                "matching_table",
                "verified_counts_figure@plot",
                name="plot_verified_counts",
            ),
            Node(
                plot_example_matches,
                ["patch_scores", "converted_patches", "patch_pairs", "params:evaluation"],
                "example_matches_figure@plot",
                name="plot_example_matches",
            ),
        ],
        tags=["evaluation"],
    )
