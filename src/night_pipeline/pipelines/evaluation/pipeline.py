"""The ``evaluation`` pipeline: ORB matching of converted patches and frames against day truth,
once per evaluation protocol (each in the namespace of its name), and the tables of every
protocol stacked with a ``protocol`` column."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.parallel import MULTICORE
from night_pipeline.pipelines.evaluation.nodes import (
    collect_verdicts,
    join_day_targets,
    plot_example_matches,
    plot_patch_grid,
    plot_verified_counts,
    score_frames,
    score_patches,
    score_patches_against_control_day,
    summarise_frame_scores,
    summarise_patch_scores,
)
from night_pipeline.pipelines.protocol_namespaces import per_protocol, stack_node
from night_pipeline.protocols import PROTOCOLS
from night_pipeline.stages import READS_ABSENT

SHARED_INPUTS = {"frame_pairs", "frame_index"}


def protocol_pipeline() -> Pipeline:
    return Pipeline(
        [
            Node(
                score_patches,
                ["converted_patches", "patch_pairs", "patches", "params:evaluation"],
                "patch_scores",
                name="score_patches", tags=[MULTICORE],
            ),
            Node(
                summarise_patch_scores,
                ["patch_scores", "params:evaluation"],
                ["matching_table", "matching_table_md", "matching_verdict"],
                name="summarise_patch_scores",
            ),
            Node(
                score_patches_against_control_day,
                ["converted_patches", "control_patch_pairs", "control_patches", "params:evaluation"],
                "control_patch_scores",
                name="score_patches_against_control_day", tags=[MULTICORE],
            ),
            Node(
                summarise_patch_scores,
                ["control_patch_scores", "params:evaluation"],
                ["control_matching_table", "control_matching_table_md", "control_matching_verdict"],
                name="summarise_control_day_scores",
            ),
            Node(
                join_day_targets,
                ["matching_table", "matching_verdict", "control_matching_table", "control_matching_verdict"],
                ["matching_table_by_target", "matching_verdict_by_target"],
                name="join_day_targets",
                tags=[READS_ABSENT],  # the control day drive is absent from some drives
            ),
            Node(
                score_frames,
                ["converted_frames", "frame_pairs", "frame_index", "params:evaluation"],
                "frame_scores",
                name="score_frames", tags=[MULTICORE],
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
        ]
    )


def create_pipeline(protocols: tuple[str, ...] = PROTOCOLS, **kwargs) -> Pipeline:
    stacked = Pipeline(
        [
            stack_node("matching_table_by_target", "matching_table", protocols),
            stack_node("frame_matching_table", "frame_matching_table", protocols),
            Node(
                collect_verdicts,
                {name: f"{name}.matching_verdict_by_target" for name in protocols},
                "matching_verdict",
                name="collect_matching_verdicts",
                tags=[READS_ABSENT],
            ),
        ]
    )
    stage = per_protocol(protocol_pipeline(), SHARED_INPUTS, {"params:evaluation"}, protocols)
    return (stage + stacked).tag("evaluation")
