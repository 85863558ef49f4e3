"""The ``mapping`` pipeline: 3-D maps of the reference day traversal, one per feature configuration
of ``mapping.features`` (features, pairs from the known poses, the configuration's matches verified
against the known epipolar geometry, points triangulated by pycolmap), each saved as a COLMAP model;
for a traversal without poses, pycolmap's incremental mapping from its images alone (``mapping.sfm``),
aligned to its GPS fixes where it has them, else scale-free."""

from kedro.pipeline import Node, Pipeline

from night_pipeline.parallel import MULTICORE
from night_pipeline.pipelines.mapping.nodes import build_day_maps


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                build_day_maps,
                ["frame_index", "raw_cameras", "stage_plan", "params:mapping"],
                ["sfm_maps", "map_report"],
                name="build_day_map",  # one node builds every map (the name the docs and --to-nodes use)
                tags=[MULTICORE],
            ),
        ],
        tags=["mapping"],
    )
