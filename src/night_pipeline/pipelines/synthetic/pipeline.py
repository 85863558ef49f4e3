"""The ``synthetic`` pipeline: a deterministic day/night drive with full ground truth."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.parallel import MULTICORE
from night_pipeline.pipelines.synthetic.nodes import (
    build_synthetic_world,
    compute_nearest_day_truth,
    describe_cameras,
    plan_synthetic_traversals,
    render_synthetic_frames,
    validate_synthetic_parameters,
)


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(validate_synthetic_parameters, "params:synthetic", "synthetic_drive_spec",
                 name="validate_synthetic_parameters"),
            Node(build_synthetic_world, "synthetic_drive_spec", "synthetic_world",
                 name="build_synthetic_world"),
            Node(plan_synthetic_traversals, ["synthetic_drive_spec", "synthetic_world"], "synthetic_plan",
                 name="plan_synthetic_traversals"),
            Node(render_synthetic_frames, ["synthetic_drive_spec", "synthetic_world", "synthetic_plan"],
                 ["raw_traversals", "raw_metadata", "raw_annotations", "synthetic_manifest"],
                 name="render_synthetic_frames", tags=[MULTICORE]),
            Node(compute_nearest_day_truth, ["raw_traversals", "raw_metadata"], "nearest_day_truth",
                 name="compute_nearest_day_truth"),
            Node(describe_cameras, "synthetic_drive_spec", "raw_cameras", name="describe_cameras"),
        ],
        tags=["synthetic"],
    )
