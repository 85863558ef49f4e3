"""Rendering of every traversal to the raw layout, frame by frame, with COCO ground truth.

Frames are rendered on worker processes, each from its own seeded random stream so the
result does not depend on the number of workers, and written by the parent one at a time
(temporary name, then rename): memory stays bounded and an interrupted run never leaves a
half-written frame under its final name.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from night_pipeline.annotation.masks import encode_rle
from night_pipeline.atomic import write_bytes
from night_pipeline.geometry import Intrinsics
from night_pipeline.parallel import pool_context
from night_pipeline.synthetic import textures as tx
from night_pipeline.synthetic.drive import pose_of
from night_pipeline.synthetic.dynamics import Mover
from night_pipeline.synthetic.render import Lighting, Shot, render
from night_pipeline.synthetic.world import ANNOTATED_CLASSES, World

CATEGORY_IDS = {name: i + 1 for i, name in enumerate(ANNOTATED_CLASSES)}
MANIFEST_NAME = "synthetic_manifest.json"

_STATE: dict = {}


def _init_worker(state: dict) -> None:
    _STATE.clear()
    _STATE.update(state)


def _render_job(job: tuple) -> tuple[str, bytes, list[dict]]:
    trav, condition, frame_index, row = job
    world: World = _STATE["world"]
    movers: list[Mover] = _STATE["movers"][trav]
    t = _STATE["times"][trav][frame_index]
    dyn = [m.at(world, t) for m in movers]
    rng = np.random.default_rng([_STATE["seed"], _STATE["traversal_index"][trav], frame_index])
    shot = Shot(pose_of(row), _STATE["intrinsics"], condition, _STATE["channels"])
    img, gb = render(world.all_surfaces(dyn), shot, world.lamp_lights, _STATE["lighting"], rng)
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode("." + _STATE["ext"], img)
    if not ok:
        raise RuntimeError(f"could not encode frame {row['frame_id']} as {_STATE['ext']}")
    objects = {o.instance: o for o in list(world.objects) + dyn}
    inst = gb.instance
    anns = []
    present = np.unique(inst)
    for iid in present[present > 0]:
        obj = objects[int(iid)]
        if obj.category not in _STATE["classes"]:
            continue
        mask = inst == iid
        area = int(mask.sum())
        if area < _STATE["min_area_px"]:
            continue
        ys, xs = np.nonzero(mask)
        x0, y0 = int(xs.min()), int(ys.min())
        anns.append({
            "category_id": CATEGORY_IDS[obj.category],
            "segmentation": encode_rle(mask),
            "area": area,
            "bbox": [x0, y0, int(xs.max()) - x0 + 1, int(ys.max()) - y0 + 1],
            "iscrowd": 0,
            "object_id": obj.object_id,
            "attributes": {k: v for k, v in obj.attributes.items() if k in ("design", "label")},
        })
    return row["frame_id"], buf.tobytes(), anns


def _jobs(metadata: dict[str, pd.DataFrame], conditions: dict[str, str]) -> Iterator[tuple]:
    for trav, frame in metadata.items():
        for i, row in enumerate(frame[["frame_id", "x", "y", "z", "qw", "qx", "qy", "qz"]]
                                .to_dict("records")):
            yield trav, conditions[trav], i, row


@dataclass(frozen=True)
class Rendering:
    """How a drive is rendered: the camera, the lights, each traversal's condition (day | night),
    the image format, the annotated classes (and the smallest instance kept), the seed of the
    per-frame noise and the worker processes."""

    intrinsics: Intrinsics
    lighting: Lighting
    conditions: dict[str, str]
    channels: int = 1
    ext: str = "png"
    classes: tuple[str, ...] = ()
    min_area_px: int = 16
    seed: int = 0
    workers: int = 1


def render_drive(world: World, movers: dict[str, list[Mover]], metadata: dict[str, pd.DataFrame],
                 root: Path, rendering: Rendering) -> tuple[dict[str, dict], dict]:
    """Render every frame of every traversal under ``root`` in the raw layout.

    Returns the COCO instance annotations per traversal and a manifest of the frames written
    (relative path -> sha256), which tells later runs which files the generator owns.
    """
    r = rendering
    intrinsics, channels, classes = r.intrinsics, r.channels, list(r.classes)
    if channels == 1:
        for ms in movers.values():
            for m in ms:
                for texture in m.textures.values():
                    tx.to_gray(texture)
    times = {t: (pd.to_datetime(m["timestamp"]) - pd.to_datetime(m["timestamp"].iloc[0]))
             .dt.total_seconds().to_numpy() for t, m in metadata.items()}
    state = {"world": world, "movers": movers, "times": times, "seed": int(r.seed),
             "traversal_index": {t: i for i, t in enumerate(metadata)}, "intrinsics": intrinsics,
             "lighting": r.lighting, "channels": channels, "ext": r.ext, "classes": set(classes),
             "min_area_px": int(r.min_area_px)}
    coco = {t: _coco_skeleton(t, classes) for t in metadata}
    files = {t: dict(zip(m["frame_id"], m["file"], strict=True)) for t, m in metadata.items()}
    frame_trav = {fid: t for t, m in metadata.items() for fid in m["frame_id"]}
    manifest: dict[str, str] = {}
    total = sum(len(m) for m in metadata.values())
    ann_id = {t: 1 for t in metadata}
    with tqdm(total=total, desc="rendering synthetic drive", unit="frame") as bar:
        for frame_id, png, anns in _run(state, _jobs(metadata, r.conditions), r.workers):
            trav = frame_trav[frame_id]
            rel = files[trav][frame_id]
            write_bytes(root / rel, png, fsync=False)
            manifest[rel] = hashlib.sha256(png).hexdigest()
            doc = coco[trav]
            image_id = len(doc["images"]) + 1
            doc["images"].append({"id": image_id, "file_name": rel, "frame_id": frame_id,
                                  "width": intrinsics.width, "height": intrinsics.height})
            for a in anns:
                doc["annotations"].append({"id": ann_id[trav], "image_id": image_id, **a})
                ann_id[trav] += 1
            bar.update()
    return coco, manifest


def _run(state: dict, jobs: Iterator[tuple], workers: int):
    if workers <= 1:
        _init_worker(state)
        yield from map(_render_job, jobs)
        return
    with ProcessPoolExecutor(workers, mp_context=pool_context(), initializer=_init_worker,
                             initargs=(state,)) as pool:
        yield from pool.map(_render_job, jobs, chunksize=4)


def _coco_skeleton(traversal: str, classes: list[str]) -> dict:
    return {
        "info": {"description": f"synthetic drive, traversal {traversal}", "version": "1.0"},
        "images": [],
        "annotations": [],
        "categories": [{"id": CATEGORY_IDS[c], "name": c,
                        "supercategory": "static" if c in ("traffic_sign", "street_lamp") else "dynamic"}
                       for c in ANNOTATED_CLASSES if c in classes],
    }
