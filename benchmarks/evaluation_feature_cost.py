"""CPU cost of the evaluation's learned-feature counts beside the thesis's ORB counts.

Times ``evaluation.scoring``'s own per-patch and per-frame work (``_score_patch``,
``_score_frame``) with ``features: [orb]`` and with a learned configuration added, on inputs of
conf/base's sizes (128-px patches, 640x512 frames) cut from the real samples in
``../shared/realdata`` (or textures when absent): per test patch, the night patch and 6 methods'
versions (the day patch itself, darkened, CLAHE'd night, another place's crops) against the day
patch and another sign's; per frame, the night frame and 6 versions against the warped day frame.
CPU seconds of this process (``time.process_time``; torch runs 1 thread as the configurations say),
so the figure holds on a loaded machine; the added CPU time of a profile is the difference per
patch (per frame) times its number of test patches x targets (test frames).

    python benchmarks/evaluation_feature_cost.py [--patches 12] [--frames 3]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from night_pipeline.evaluation.scoring import _score_frame, _score_patch

REALDATA = Path(__file__).resolve().parents[1].parent / "shared" / "realdata"
PARAMS = {
    "orb": {
        "nfeatures": 500,
        "scaleFactor": 1.2,
        "nlevels": 4,
        "edgeThreshold": 12,
        "patchSize": 12,
        "fastThreshold": 10,
    },
    "frame_orb": {
        "nfeatures": 2000,
        "scaleFactor": 1.2,
        "nlevels": 8,
        "edgeThreshold": 19,
        "patchSize": 19,
        "fastThreshold": 10,
    },
    "tolerance_px": 3.0,
    "frame_tolerance_px": 4.0,
    "ransac_threshold_px": 3.0,
}


def _frames() -> list[np.ndarray]:
    paths = sorted(REALDATA.glob("*/*.jpg"))
    if not paths:
        rng = np.random.default_rng(0)
        return [
            cv2.GaussianBlur(rng.integers(0, 255, (512, 640), dtype=np.uint8), (0, 0), 3) for _ in range(4)
        ]
    return [
        cv2.resize(cv2.imread(str(p), cv2.IMREAD_GRAYSCALE), (640, 512), interpolation=cv2.INTER_AREA)
        for p in paths
    ]


def _versions(day: np.ndarray, night: np.ndarray, other: np.ndarray) -> dict[str, np.ndarray]:
    clahe = cv2.createCLAHE(2.0, (8, 8))
    return {
        "same": day,
        "dark": (day // 4).astype(np.uint8),
        "clahe": clahe.apply(night),
        "blur": cv2.GaussianBlur(day, (0, 0), 2),
        "other": other,
        "other_clahe": clahe.apply(other),
    }


def _cpu(fn) -> float:
    t = time.process_time()
    fn()
    return time.process_time() - t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--patches", type=int, default=12)
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--conf", default="aliked_lightglue")
    ap.add_argument("--patch-keypoints", type=int, nargs="+", default=[128, 256, 512, 1024])
    ap.add_argument("--frame-keypoints", type=int, nargs="+", default=[512, 1024])
    args = ap.parse_args()
    frames, rng = _frames(), np.random.default_rng(0)

    def crop(img):
        y, x = rng.integers(0, img.shape[0] - 128), rng.integers(0, img.shape[1] - 128)
        return img[y : y + 128, x : x + 128]

    jobs = []
    for k in range(args.patches):
        day, night, other, chance = (crop(frames[(k + i) % len(frames)]) for i in range(4))
        pair, chance_pair = np.hstack([night, day]), np.hstack([chance, chance])
        jobs.append((f"p{k}", "s", True, "c", pair, chance_pair, _versions(day, night, other)))
    out = {"inputs": "realdata" if sorted(REALDATA.glob("*/*.jpg")) else "textures", "conf": args.conf}
    orb = {**PARAMS, "features": ["orb"]}
    _score_patch(jobs[0], {**orb, "features": ["orb", args.conf]})  # build the models once
    base = _cpu(lambda: [_score_patch(j, orb) for j in jobs]) / len(jobs)
    out["patch_orb_cpu_s"] = round(base, 4)
    for n in args.patch_keypoints:
        p = {**orb, "features": ["orb", args.conf], "feature_overrides": {"patches": {"max_keypoints": n}}}
        added = _cpu(lambda p=p: [_score_patch(j, p) for j in jobs]) / len(jobs) - base
        out[f"patch_added_cpu_s_at_{n}_keypoints"] = round(added, 4)
        print(json.dumps({n: out[f"patch_added_cpu_s_at_{n}_keypoints"]}), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        fjobs = []
        h = np.array([[1.0, 0, 6.0], [0, 1.0, -4.0], [0, 0, 1]])
        for k in range(args.frames):
            day = frames[k % len(frames)]
            night = (cv2.warpPerspective(day, h, (640, 512)) // 5).astype(np.uint8)
            cv2.imwrite(f"{tmp}/d{k}.png", day)
            cv2.imwrite(f"{tmp}/n{k}.png", night)
            other = frames[(k + 1) % len(frames)]
            fjobs.append(
                (
                    f"n{k}",
                    f"{tmp}/n{k}.png",
                    f"{tmp}/d{k}.png",
                    h,
                    _versions(cv2.warpPerspective(day, h, (640, 512)), night, other),
                )
            )
        base = _cpu(lambda: [_score_frame(j, orb) for j in fjobs]) / len(fjobs)
        out["frame_orb_cpu_s"] = round(base, 4)
        for n in args.frame_keypoints:
            p = {**orb, "features": ["orb", args.conf], "feature_overrides": {"frames": {"max_keypoints": n}}}
            added = _cpu(lambda p=p: [_score_frame(j, p) for j in fjobs]) / len(fjobs) - base
            out[f"frame_added_cpu_s_at_{n}_keypoints"] = round(added, 3)
            print(json.dumps({n: out[f"frame_added_cpu_s_at_{n}_keypoints"]}), flush=True)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
