"""Nodes of the ``synthetic`` pipeline: thin wiring around ``night_pipeline.synthetic``."""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.atomic import write_bytes
from night_pipeline.geometry import Intrinsics
from night_pipeline.synthetic import spec
from night_pipeline.synthetic.drive import nearest_day_truth, plan_traversal
from night_pipeline.synthetic.dynamics import place_dynamic_objects
from night_pipeline.synthetic.render import Lighting
from night_pipeline.synthetic.world import ANNOTATED_CLASSES, World, build_world
from night_pipeline.synthetic.writer import MANIFEST_NAME, Rendering, render_drive


def _load_partitions(partitions: dict, order: list[str]) -> dict[str, pd.DataFrame]:
    """Materialise lazily loaded partitions (callables) in the traversal order of ``order``."""
    missing = [t for t in order if t not in partitions]
    if missing:
        raise KeyError(f"raw_metadata has no table for traversal(s) {missing}")
    return {t: partitions[t]() if callable(partitions[t]) else partitions[t] for t in order}


def _intrinsics(params: dict) -> Intrinsics:
    image = params["image"]
    return Intrinsics.from_fov(int(image["width"]), int(image["height"]), float(image["hfov_deg"]))


def validate_synthetic_parameters(params: dict) -> dict:
    """Check the parameters and the output folder before any work; returns the parameters, with
    ``named_set`` (a harder benchmark of ``named_sets``) merged in when one is named.

    Fails with a message naming the parameter, or naming a file in ``raw_root`` that the
    generator did not write (it never overwrites a user's data).
    """
    params = spec.apply_named_set(params)
    spec.validate(params)
    spec.check_output_root(Path(params["raw_root"]))
    return params


def build_synthetic_world(params: dict) -> World:
    """Build the static 3-D world (route, road, facades, signs, lamps) from the seed."""
    return build_world(params["world"], seed=int(params["seed"]),
                       rgb=int(params["image"].get("channels", 1)) == 3)


def plan_synthetic_traversals(params: dict, world: World) -> dict:
    """Frame timing, true poses and GPS of every traversal.

    Returns the plan: the ``traversals`` table and one metadata table per traversal. They are
    published to the raw layout by :func:`render_synthetic_frames`, once their frames exist.
    """
    ext = params["image"].get("format", "png")
    metadata = {}
    for i, trav in enumerate(params["traversals"]):
        rng = np.random.default_rng([int(params["seed"]), i, 1])
        metadata[trav["name"]] = plan_traversal(world, trav, params, ext, rng)
    cam = params["camera"].get("name", "cam0")
    traversals = pd.DataFrame([
        {"traversal": t["name"], "condition": t["condition"], "cameras": cam,
         "frames": len(metadata[t["name"]]), "source": "synthetic"} for t in params["traversals"]])
    return {"traversals": traversals, "metadata": metadata}


def render_synthetic_frames(params: dict, world: World, plan: dict) -> tuple[pd.DataFrame, dict, dict, dict]:
    """Render every frame into ``raw_root``; return the traversals table, the metadata tables,
    the COCO annotations and the manifest — written after the frames, so a reader of the raw
    layout never finds a metadata row whose frame is not there yet.

    Dynamic objects are placed per traversal from its own random stream.
    """
    root = Path(params["raw_root"])
    seed = int(params["seed"])
    metadata = plan["metadata"]
    conditions = {t["name"]: t["condition"] for t in params["traversals"]}
    first_free = max(o.instance for o in world.objects) + 1
    movers = {
        t["name"]: place_dynamic_objects(world, np.random.default_rng([seed, i, 2]),
                                         params.get("dynamic_objects") or {}, first_free)
        for i, t in enumerate(params["traversals"])}
    manifest_path = root / MANIFEST_NAME
    old = json.loads(manifest_path.read_text())["frames"] if manifest_path.exists() else {}
    planned = {rel: "" for m in metadata.values() for rel in m["file"]}
    # claim the planned files first, so an interrupted run leaves nothing unowned behind
    write_bytes(manifest_path, json.dumps({"status": "rendering", "frames": {**old, **planned}},
                                           indent=1, sort_keys=True).encode())
    known = {f.name for f in fields(Lighting)}
    lighting = Lighting(**{k: v for k, v in (params.get("lighting") or {}).items() if k in known})
    rendering = Rendering(
        _intrinsics(params), lighting, conditions, channels=int(params["image"].get("channels", 1)),
        ext=params["image"].get("format", "png"),
        classes=tuple(params["annotation"].get("classes", ANNOTATED_CLASSES)),
        min_area_px=int(params["annotation"].get("min_area_px", 16)), seed=seed,
        workers=checks.workers("synthetic.workers", params.get("workers", 1)))
    coco, frames = render_drive(world, movers, metadata, root, rendering)
    spec.prune_stale(root, old, frames)
    manifest = {"status": "complete", "generator": "night_pipeline.synthetic", "seed": seed,
                "frames": frames}
    return plan["traversals"], metadata, coco, manifest


def compute_nearest_day_truth(traversals: pd.DataFrame, metadata: dict) -> pd.DataFrame:
    """For every night frame, the true nearest frame of each day traversal (evaluation only)."""
    conditions = dict(zip(traversals["traversal"], traversals["condition"], strict=True))
    return nearest_day_truth(_load_partitions(metadata, list(conditions)), conditions)


def describe_cameras(params: dict) -> dict:
    """Pinhole intrinsics of the drive's camera, keyed by camera name."""
    return {params["camera"].get("name", "cam0"): _intrinsics(params).to_dict()}
