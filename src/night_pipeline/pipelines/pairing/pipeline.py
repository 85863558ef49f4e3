"""The ``pairing`` pipeline: night frames paired with day frames, and its metrics."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.parallel import MULTICORE
from night_pipeline.pipelines.pairing.nodes import (
    evaluate_pairs,
    pair_by_gps_only,
    pair_night_with_control_day,
    pair_night_with_day,
)


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(pair_night_with_day, ["frame_index", "params:pairing"], "frame_pairs",
                 name="pair_night_with_day", tags=[MULTICORE]),
            Node(pair_night_with_control_day, ["frame_index", "params:pairing", "params:control_day"],
                 "control_frame_pairs",
                 name="pair_night_with_control_day", tags=[MULTICORE]),
            Node(pair_by_gps_only, ["frame_index", "params:pairing"], "gps_baseline_pairs",
                 name="pair_by_gps_only"),
            Node(evaluate_pairs, ["frame_pairs", "gps_baseline_pairs", "frame_index", "nearest_day_truth",
                                  "params:pairing"], "pairing_metrics", name="evaluate_pairs"),
        ],
        tags=["pairing"],
    )
