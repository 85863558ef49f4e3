"""The one scaffold of the protocol-dependent pipelines: a namespaced copy of a stage's nodes per
evaluation protocol (``night_pipeline.protocols``), and the node that stacks their tables."""

from __future__ import annotations

from kedro.pipeline import Node, Pipeline, pipeline

from night_pipeline.protocols import PROTOCOLS
from night_pipeline.stages import READS_ABSENT


def per_protocol(
    stage: Pipeline, inputs: set[str], parameters: set[str], protocols: tuple[str, ...] = PROTOCOLS
) -> Pipeline:
    """``stage`` once per protocol in the namespace of its name. ``inputs`` and ``parameters`` are
    shared by every protocol; ``params:protocol``, where the stage reads it, is the protocol's block."""
    own = {"params:protocol"} & set(stage.inputs())
    return sum(
        (
            pipeline(
                stage,
                namespace=name,
                inputs=inputs,
                parameters={p: p for p in parameters} | {p: f"params:protocols.{name}" for p in own},
            )
            for name in protocols
        ),
        Pipeline([]),
    )


def stack_node(table: str, output: str, protocols: tuple[str, ...] = PROTOCOLS) -> Node:
    """Every protocol's ``table`` as ``output``, with a ``protocol`` column; a protocol the drive
    cannot run (left out) is read as absent."""
    from night_pipeline.pipelines.evaluation.nodes import stack_protocol_tables  # evaluation imports us

    return Node(
        stack_protocol_tables,
        {name: f"{name}.{table}" for name in protocols},
        output,
        name=f"stack_{output}s",
        tags=[READS_ABSENT],
    )
