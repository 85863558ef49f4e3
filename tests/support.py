"""Helpers shared by test modules (import as ``tests.support``; fixtures stay in conftest)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from night_pipeline.geometry import Intrinsics

METADATA_COLUMNS = [
    "frame_id",
    "camera",
    "file",
    "timestamp",
    "latitude",
    "longitude",
    "altitude",
    "heading_deg",
    "x",
    "y",
    "z",
    "qw",
    "qx",
    "qy",
    "qz",
]


def frame_image(value, shape=(24, 32)):
    """A noisy grey frame of mean ``value`` (seeded by it)."""
    rng = np.random.default_rng(value)
    return np.clip(rng.normal(value, 20, shape), 0, 255).astype(np.uint8)


def raw_layout(root: Path, n=8, conditions=("day", "")):
    """Traversals ``t0, t1, ...`` of ``n`` good frames each in the raw layout (frames written,
    tables returned, not written); returns ``(traversals, {traversal: metadata})``."""
    tables = {}
    for t, cond in enumerate(conditions):
        trav = f"t{t}"
        rows = []
        for i in range(n):
            rel = f"{trav}/cam0/{trav}_{i:03d}.png"
            (root / rel).parent.mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(root / rel), frame_image(200 if cond == "day" else 30))
            rows.append(
                [
                    f"{trav}_{i:03d}",
                    "cam0",
                    rel,
                    f"2020-01-01T00:00:{i:02d}",
                    44.0 + i * 1e-5,
                    -96.0,
                    500.0,
                    0.0,
                    float(i),
                    0.0,
                    1.4,
                    1.0,
                    0.0,
                    0.0,
                    0.0,
                ]
            )
        tables[trav] = pd.DataFrame(rows, columns=METADATA_COLUMNS)
    traversals = pd.DataFrame(
        {
            "traversal": list(tables),
            "condition": list(conditions),
            "cameras": "cam0",
            "frames": n,
            "source": "test",
        }
    )
    return traversals, tables


def ingestion_params(root, **kw) -> dict:
    return {
        "format": "raw_layout",
        "raw_root": str(root),
        "workers": 1,
        "chunksize": 2,
        "max_bad_fraction": 0.5,
        "night_luminance_threshold": 0.25,
        **kw,
    }


def pinhole_cameras(frames: dict[str, tuple[int, int]], hfov_deg: float = 60.0) -> dict:
    """``cameras.json`` content: ``{camera: (width, height)}`` as PINHOLE cameras."""
    return {
        cam: {"model": "PINHOLE", **dataclasses.asdict(Intrinsics.from_fov(w, h, hfov_deg))}
        for cam, (w, h) in frames.items()
    }


REALDATA = Path(__file__).resolve().parents[2] / "shared" / "realdata"  # ../shared/realdata


def require_realdata(*samples: Path) -> None:
    """Skip the calling test when a real-data sample is absent, except under CI (``CI=true``,
    where ``.ci/run`` lays ``shared/`` beside the clone): there the test fails, naming what is
    missing, so a CI that has lost the samples cannot pass by running none of their tests."""
    import os

    import pytest

    missing = [str(s) for s in samples if not Path(s).is_dir()]
    if not missing:
        return
    if os.environ.get("CI", "").strip().lower() in {"true", "1", "yes"}:
        pytest.fail(f"CI=true and the shared real data is missing: {missing} (../shared/realdata)", False)
    pytest.skip(f"shared real data absent: {missing}")


def sample_layout(root: Path, sample: Path, day_prefix: str) -> None:
    """A folder of bare real frames (``../shared/realdata/<sample>``) in the raw layout: day frames
    are those named ``<day_prefix>*``; metadata without GPS or poses; one camera per traversal
    (the Aachen sample's day and night frames differ in size)."""
    import shutil

    rows = {"day": [], "night": []}
    for path in sorted(sample.glob("*.jpg")):
        trav = "day" if path.name.startswith(day_prefix) else "night"
        rel = f"{trav}/cam_{trav}/{path.name}"
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(path, root / rel)
        rows[trav].append({"frame_id": f"{trav}_{path.stem}", "camera": f"cam_{trav}", "file": rel})
    for trav, table in rows.items():
        pd.DataFrame(table).to_csv(root / trav / "metadata.csv", index=False)
    pd.DataFrame({"traversal": ["day", "night"], "condition": ["day", "night"]}).to_csv(
        root / "traversals.csv", index=False
    )
    sizes = {}
    for trav in rows:
        h, w = cv2.imread(str(root / rows[trav][0]["file"])).shape[:2]
        sizes[f"cam_{trav}"] = (w, h)
    (root / "cameras.json").write_text(json.dumps(pinhole_cameras(sizes)))


def ingest(traversals, metadata: dict, params: dict, cameras: dict | None = None):
    """The three ingestion nodes on a raw layout as Kedro would call them: the image files
    through the catalog's ``FrameFolderDataset``; ``cameras`` default to PINHOLE cameras of
    the most common size of each camera's frames that decode."""
    from night_pipeline.datasets.frame_folder_dataset import FrameFolderDataset
    from night_pipeline.pipelines.ingestion.nodes import build_frame_index, inspect_listed_frames, list_frames

    root = params.get("raw_root") or params.get("cambridge_root")
    frames = FrameFolderDataset(path=str(root)).load()
    loaders = {k: (v if callable(v) else (lambda v=v: v)) for k, v in (metadata or {}).items()}
    inspection = inspect_listed_frames(list_frames(traversals, loaders, frames, params), params)
    if cameras is None:
        decoded = inspection["frames"]
        sizes = {
            cam: tuple(int(v) for v in group[["width", "height"]].value_counts().index[0])
            for cam, group in decoded.groupby("camera")
        }
        cameras = pinhole_cameras(sizes)
    return build_frame_index(inspection, cameras, params)


def stage_plan_running_all() -> dict:
    """A ``stage_plan`` in which every gated stage and every protocol runs (a labelled, posed drive
    with two night traversals)."""
    from night_pipeline.protocols import PROTOCOLS, protocol_gate
    from night_pipeline.stages import GATES

    gates = {**GATES, **{protocol_gate(p): "the night traversals it names" for p in PROTOCOLS}}
    return {gate: {"runs": True, "needs": needs, "reason": None} for gate, needs in gates.items()}


def hand_bootstrap_t(values, groups, n_boot, seed, level=0.95):
    """The studentized bootstrap by sign written out: the same draws of the signs; each resample's
    pooled mean minus the sample's over the resample's own cluster-robust (CR1) standard error
    (resamples with no spread left out); the sample's mean minus those t quantiles times its own."""
    values, groups = np.asarray(values, float), np.asarray(groups)
    labels = sorted(set(groups))
    members = [values[groups == s] for s in labels]

    def mean_se(parts):
        pooled = np.concatenate(parts)
        m, g = pooled.mean(), len(parts)
        resid = [np.sum(p - m) for p in parts]
        return m, np.sqrt(g / (g - 1) * np.sum(np.square(resid))) / len(pooled)

    m, se = mean_se(members)
    picks = np.random.default_rng(seed).integers(0, len(labels), size=(n_boot, len(labels)))
    ts = []
    for row in picks:
        mb, seb = mean_se([members[p] for p in row])
        if seb > 0:
            ts.append((mb - m) / seb)
    q_lo, q_hi = np.quantile(ts, [(1 - level) / 2, (1 + level) / 2])
    return m - q_hi * se, m - q_lo * se


def run_session(project: Path, env: str, pipeline_names: list[str]) -> None:
    """``kedro run --env <env> --pipelines ...`` of a project copy in this process, as the CLI does:
    from the project's root (relative paths start there), with the incremental runner."""
    import os

    from kedro.framework.session import KedroSession
    from kedro.framework.startup import bootstrap_project

    from night_pipeline.runners import IncrementalRunner

    bootstrap_project(project)
    cwd = os.getcwd()
    os.chdir(project)
    try:
        with KedroSession.create(project_path=project, env=env) as session:
            session.run(pipeline_names=pipeline_names, runner=IncrementalRunner())
    finally:
        os.chdir(cwd)


# Debian's chromium, as .ci/run installs it, and flags that keep it off the network
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]


# the evaluation scorers' parameter block at a size the node tests score in seconds
EVALUATION_PARAMS = {
    "seed": 0,
    "proposed_method": "patch_pix2pix",
    "method_order": ["night_input", "clahe", "patch_pix2pix"],
    "orb": {
        "nfeatures": 500,
        "scaleFactor": 1.2,
        "nlevels": 4,
        "edgeThreshold": 12,
        "patchSize": 12,
        "fastThreshold": 10,
    },
    "frame_orb": {"nfeatures": 1000, "nlevels": 4, "edgeThreshold": 12, "patchSize": 12, "fastThreshold": 10},
    "frame_feature_border_px": 8,
    "tolerance_px": 3.0,
    "frame_tolerance_px": 3.0,
    "ransac_threshold_px": 3.0,
    "bootstrap_samples": 200,
    "grid_rows": 2,
    "thesis_reported": {"night_input": 20.8, "patch_pix2pix": 110.8},
}
