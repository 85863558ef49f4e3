"""Which stages a dataset can feed: instance labels and camera poses are optional inputs.

A user's own drive often has frames and metadata only. The stages that need more — instance
labels for segmentation and everything cut from its
instances, camera poses for pose regression and the map — are *left out* for such a drive,
each with one reason and what to add, instead of failing. :func:`plan_stages` decides from
the data once (the ``stage_plan`` artefact); the first node of a gated stage calls
:func:`require`, which raises :class:`StageSkipped`; the incremental runner leaves that node
and everything that needs its outputs out of the run — except the nodes tagged
:data:`READS_ABSENT`, which read such an input (an ``OptionalDataset``) as absent — and the
report says why.

A stage that is *enabled* (its requirement is met) but gets zero usable inputs still fails,
as every bad input does: leaving out is for what the dataset does not claim to have.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.ingestion.sources import POSE_COLUMNS

# what to add, in a left-out gate's reason
ADD_LABELS = (
    "instance labels in one of the three formats (annotation.sources: coco | labelme | cvat, "
    "or <traversal>/instances_coco.json)"
)
ADD_DETECTOR = (
    "or a local COCO Mask R-CNN checkpoint (segmentation.models.<model>.model.pretrained_weights "
    "with pretrained_label_set: coco, used for inference only)"
)
ADD_POSES = "camera poses in metadata.csv (x, y, z, qw, qx, qy, qz)"

# the tag of a node that reads an optional input as absent when the stage making it is left out
# (the report, translation without patches); any other consumer is left out with that stage
READS_ABSENT = "reads_absent_inputs"

GATES = {
    "segmentation": "instance labels on training frames, or a COCO checkpoint for every model",
    "segmentation_metrics": "instance labels on test frames",
    "pose_regression": "camera poses",
    "mapping": "camera poses of the map traversal",
}


class StageSkipped(Exception):  # noqa: N818  (a decision, not an error: the runner leaves the stage out)
    """Raised by a node whose stage the data cannot feed; ``reason`` says why and what to add."""

    def __init__(self, gate: str, reason: str) -> None:
        super().__init__(
            f"{gate} left out: {reason}. The default `kedro run` (the incremental runner) leaves "
            f"such stages out and runs the rest; with another runner, name the stages that can run "
            f"(--pipelines)."
        )
        self.gate = gate
        self.reason = reason

    def __reduce__(self) -> tuple:  # raised in a worker process, re-raised here by its arguments
        return type(self), (self.gate, self.reason)


def _labelled_frames(annotations: dict) -> set[str]:
    by_image = {im["id"]: im.get("frame_id") for im in annotations.get("images", [])}
    return {by_image[a["image_id"]] for a in annotations.get("annotations", []) if a["image_id"] in by_image}


def posed(frame_index: pd.DataFrame) -> pd.Series:
    """Per frame: every pose column present and finite."""
    if not set(POSE_COLUMNS) <= set(frame_index.columns):
        return pd.Series(False, index=frame_index.index)
    values = frame_index[POSE_COLUMNS].apply(pd.to_numeric, errors="coerce").to_numpy(float)
    return pd.Series(np.isfinite(values).all(axis=1), index=frame_index.index)


def _inference_ready(model: dict) -> bool:
    """A model block naming a COCO checkpoint to use as it is (no training, so no labels)."""
    return model.get("pretrained_label_set") == "coco" and bool(model.get("pretrained_weights"))


def plan_stages(
    frame_index: pd.DataFrame,
    annotations: dict,
    data_split: pd.DataFrame,
    **settings: Any,
) -> dict[str, dict]:
    """``{gate: {"runs": bool, "needs": str, "reason": str | None}}`` for every gate in :data:`GATES`,
    and one gate ``protocol:<name>`` per evaluation protocol.

    Args:
        frame_index: the ingested frames (poses are NaN where the metadata has none).
        settings: ``map_traversal``, ``segmentation_models`` and ``protocols`` below (each may be
            absent).
        annotations: the canonical label set (possibly without any annotation).
        data_split: ``frame_id`` -> ``split`` (train / val / test).
        map_traversal: the traversal the map is built from (from its known poses; see
            ``map_from_images``).
        map_from_images: where the map traversal's frames lack poses (all or some), build its map
            from the images alone (SfM: ``mapping.sfm_from_images``) instead of leaving mapping
            out (``mapping.sfm.enabled``; off when not given). The mapping gate's ``method`` says
            which (``triangulation`` | ``sfm_from_images``) and ``how``, in words, e.g. "SfM from
            images (aligned to the GPS fixes of 31 of 31 frames)" or "SfM from images (scale-free:
            ...)".
        segmentation_models: ``segmentation.models``; a model whose ``model`` block names a local
            ``pretrained_weights`` with ``pretrained_label_set: coco`` needs no labels (inference only).
        protocols: the ``protocols`` block; a protocol naming a night traversal the drive lacks is
            left out.
    """
    s = checks.with_defaults(
        {"map_traversal": None, "segmentation_models": None, "protocols": None, "map_from_images": False},
        settings,
        "the stage plan",
    )
    map_traversal, segmentation_models = s["map_traversal"], s["segmentation_models"]
    protocols = s["protocols"]
    labelled = _labelled_frames(annotations)
    split = data_split.set_index("frame_id")["split"] if len(data_split) else pd.Series(dtype=str)
    train_labelled = sum(split.get(f) == "train" for f in labelled)
    test_labelled = sum(split.get(f) == "test" for f in labelled)
    models = segmentation_models or {}
    checkpoints = bool(models) and all(_inference_ready(m.get("model") or {}) for m in models.values())
    has_pose = posed(frame_index)
    n_posed = int(has_pose.sum())

    def no(why: str, add: str) -> tuple[bool, str]:
        return False, f"{why}; add {add}"

    decisions = {
        "segmentation": (True, None)
        if train_labelled or checkpoints
        else no(
            f"no instance label on a training frame ({len(labelled)} labelled frames in all)",
            f"{ADD_LABELS}, {ADD_DETECTOR}",
        ),
        "segmentation_metrics": (True, None)
        if test_labelled
        else no(f"no instance label on a test frame ({len(labelled)} labelled frames in all)", ADD_LABELS),
        "pose_regression": (True, None)
        if n_posed
        else no(f"no frame has a camera pose (0 of {len(frame_index)})", ADD_POSES),
    }
    in_map = frame_index["traversal"] == map_traversal
    method = {"method": "triangulation", "how": "triangulation of the known poses"}
    if s["map_from_images"] and in_map.any() and not (has_pose | ~in_map).all():
        decisions["mapping"] = (True, None)
        method = {
            "method": "sfm_from_images",
            "how": map_from_images_said(frame_index[in_map], map_traversal),
        }
    elif not n_posed:
        decisions["mapping"] = no(f"no frame has a camera pose (0 of {len(frame_index)})", ADD_POSES)
    elif in_map.any() and not (has_pose & in_map).any():
        decisions["mapping"] = no(
            f"no frame of the map traversal {map_traversal!r} has a camera pose (0 of {int(in_map.sum())})",
            ADD_POSES,
        )
    else:  # posed (a map traversal that does not exist fails in mapping, naming it)
        decisions["mapping"] = (True, None)
    plan = {
        gate: {"runs": bool(runs), "needs": GATES[gate], "reason": reason}
        for gate, (runs, reason) in decisions.items()
    }
    if plan["mapping"]["runs"]:
        plan["mapping"].update(method)
    return {**plan, **_protocol_gates(frame_index, protocols or {})}


def map_from_images_said(frames: pd.DataFrame, traversal: str | None) -> str:
    """How a map from the images of ``frames`` will be placed (``sfm_from_images.positions_said``):
    onto their poses where three or more have one, else onto their valid GPS fixes, else
    scale-free."""
    from night_pipeline.mapping.sfm_from_images import positions_said

    n_posed = int(posed(frames).sum())
    if n_posed >= 3:
        return positions_said("poses", n_posed, len(frames))
    valid = frames["gps_valid"].fillna(False).astype(bool) if "gps_valid" in frames.columns else None
    n_gps = int(valid.sum()) if valid is not None else 0
    if n_gps >= 3:
        return positions_said("gps", n_gps, len(frames))
    return positions_said("none", 0, len(frames), repr(traversal))


def _protocol_gates(frame_index: pd.DataFrame, blocks: dict) -> dict[str, dict]:
    from night_pipeline import protocols  # it imports this module (StageSkipped)

    gates = {}
    for name, block in blocks.items():
        protocol = protocols.Protocol.from_params(block)
        why_not = protocols.cannot_run(protocol, frame_index)
        needs = "the night traversals it names" if protocol.split == "by_traversal" else "nothing more"
        gates[protocols.protocol_gate(name)] = {"runs": why_not is None, "needs": needs, "reason": why_not}
    return gates


def require(stage_plan: dict, gate: str) -> None:
    """Raise :class:`StageSkipped` when ``stage_plan`` leaves ``gate`` out."""
    if gate not in stage_plan:
        raise KeyError(f"stage_plan has no gate {gate!r} (it has {sorted(stage_plan)})")
    decision = stage_plan[gate]
    if not decision["runs"]:
        raise StageSkipped(gate, decision["reason"])


def left_out(stage_plan: dict | None) -> dict[str, str]:
    """``{gate: reason}`` of every gate ``stage_plan`` leaves out (none without a plan)."""
    return {g: d["reason"] for g, d in (stage_plan or {}).items() if not d["runs"]}
