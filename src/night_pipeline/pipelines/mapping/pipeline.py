"""The ``mapping`` pipeline: a 3-D map of the reference day traversal (features, pairs from the
known poses, verified matches, points triangulated by pycolmap), saved as a COLMAP model."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.parallel import MULTICORE
from night_pipeline.pipelines.mapping.nodes import build_day_map


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                build_day_map,
                ["frame_index", "raw_cameras", "stage_plan", "params:mapping"],
                ["sfm_map", "map_report"],
                name="build_day_map", tags=[MULTICORE],
            ),
        ],
        tags=["mapping"],
    )
