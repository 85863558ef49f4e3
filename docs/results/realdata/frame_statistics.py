"""Real and synthetic frames side by side on simple statistics (docs/results/realdata/README.md).

Per frame: median and 95th-percentile luminance (0..1), a noise estimate (Immerkær's: the
mean absolute response to a mask that cancels linear image structure, in 0..255 grey levels),
sharpness (variance of the Laplacian), ORB keypoints per megapixel; per day/night pair of the
same place: ORB matches that pass Lowe's ratio test and a RANSAC homography (the pairing's
verification), on the frames as they are and after CLAHE. Every frame is read as 8-bit grey at its own size.

    python docs/results/realdata/frame_statistics.py --synthetic <p>/data/01_raw/synthetic_drive \\
        --pairs <p>/data/03_primary/frame_pairs.parquet --index <p>/data/03_primary/frame_index.parquet

``--synthetic``: a drive rendered by ``kedro run --pipelines synthetic,ingestion,pairing``
(conf/base); ``--pairs``/``--index``: that run's pairing, whose verified pairs give the
synthetic day/night pairs of a place. The real samples have no truth: each night frame is
matched against every day frame of its sample, and its best day frame (most verified matches on
CLAHE frames) stands for the pair of the same place.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

REAL = Path(__file__).resolve().parents[4] / "shared" / "realdata"
OUT = Path(__file__).resolve().parent


NOISE_MASK = np.array([[1, -2, 1], [-2, 4, -2], [1, -2, 1]], np.float64)


def noise_sigma(gray: np.ndarray) -> float:
    """Immerkær (1996), "Fast noise variance estimation": sigma of additive Gaussian noise."""
    response = cv2.filter2D(gray.astype(np.float64), -1, NOISE_MASK)[1:-1, 1:-1]
    return float(np.sqrt(np.pi / 2) * np.abs(response).mean() / 6)


def frame_statistics(gray: np.ndarray) -> dict:
    lum = gray.astype(np.float64) / 255.0
    orb = cv2.ORB_create(nfeatures=200_000)
    keypoints = orb.detect(gray, None)
    return {
        "median_luminance": float(np.median(lum)),
        "p95_luminance": float(np.percentile(lum, 95)),
        "noise_sigma": noise_sigma(gray),
        "sharpness": float(cv2.Laplacian(gray, cv2.CV_64F).var()),
        "orb_keypoints_per_mp": len(keypoints) / (gray.size / 1e6),
    }


def verified_matches(night: np.ndarray, day: np.ndarray, clahe: bool) -> int:
    """Ratio-test ORB matches consistent with one RANSAC homography (4 px), night vs day."""
    if clahe:
        op = cv2.createCLAHE(2.0, (8, 8))
        night, day = op.apply(night), op.apply(day)
    orb = cv2.ORB_create(nfeatures=4000)
    k1, d1 = orb.detectAndCompute(night, None)
    k2, d2 = orb.detectAndCompute(day, None)
    if d1 is None or d2 is None or len(k1) < 4 or len(k2) < 4:
        return 0
    good = [
        m[0]
        for m in cv2.BFMatcher(cv2.NORM_HAMMING).knnMatch(d1, d2, k=2)
        if len(m) == 2 and m[0].distance < 0.85 * m[1].distance
    ]
    if len(good) < 4:
        return 0
    p1 = np.float32([k1[g.queryIdx].pt for g in good])
    p2 = np.float32([k2[g.trainIdx].pt for g in good])
    _, inliers = cv2.findHomography(p1, p2, cv2.USAC_DEFAULT, 4.0)
    return int(inliers.sum()) if inliers is not None else 0


def _gray(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise FileNotFoundError(f"{path} cannot be read")
    return img


def collect(synthetic: Path, pairs: pd.DataFrame, index: pd.DataFrame, n_synthetic: int) -> tuple:
    frames, matches = [], []
    robotcar, aachen = REAL / "robotcar_sample", REAL / "aachen_sample"
    sets = {
        ("robotcar", "day"): sorted(robotcar.glob("db*.jpg")),
        ("robotcar", "night"): sorted(robotcar.glob("query*.jpg")),
        ("aachen", "day"): sorted(aachen.glob("ref*.jpg")),
        ("aachen", "night"): sorted(aachen.glob("query*.jpg")),
    }
    paths = index.set_index("frame_id")["path"]
    verified = pairs[pairs["status"] == "verified"].sort_values("night_frame_id")
    chosen = verified.iloc[np.linspace(0, len(verified) - 1, n_synthetic).round().astype(int)]
    sets[("synthetic", "day")] = [synthetic / paths[f] for f in chosen["day_frame_id"]]
    sets[("synthetic", "night")] = [synthetic / paths[f] for f in chosen["night_frame_id"]]
    for (source, condition), files in sets.items():
        for f in files:
            frames.append(
                {"source": source, "condition": condition, "frame": f.name, **frame_statistics(_gray(f))}
            )
    # the real samples have no truth: every night frame against every day frame of its sample
    real_pairs = [
        (src, night, day)
        for src in ("robotcar", "aachen")
        for night in sets[(src, "night")]
        for day in sets[(src, "day")]
    ]
    synthetic_pairs = [
        ("synthetic", synthetic / paths[r.night_frame_id], synthetic / paths[r.day_frame_id])
        for r in chosen.itertuples()
    ]
    for source, night, day in real_pairs + synthetic_pairs:
        n, d = _gray(night), _gray(day)
        matches.append(
            {
                "source": source,
                "night": night.name,
                "day": day.name,
                "verified_matches": verified_matches(n, d, clahe=False),
                "verified_matches_clahe": verified_matches(n, d, clahe=True),
            }
        )
    return pd.DataFrame(frames), pd.DataFrame(matches)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--synthetic", type=Path, required=True)
    ap.add_argument("--pairs", type=Path, required=True)
    ap.add_argument("--index", type=Path, required=True)
    ap.add_argument("--synthetic-frames", type=int, default=12)
    args = ap.parse_args()
    frames, matches = collect(
        args.synthetic, pd.read_parquet(args.pairs), pd.read_parquet(args.index), args.synthetic_frames
    )
    summary = frames.groupby(["source", "condition"], sort=False).median(numeric_only=True).round(3)
    summary.insert(0, "frames", frames.groupby(["source", "condition"], sort=False).size())
    best = matches.loc[matches.groupby(["source", "night"], sort=False)["verified_matches_clahe"].idxmax()]
    pair_summary = best.groupby("source", sort=False)[["verified_matches", "verified_matches_clahe"]].median()
    pair_summary.insert(0, "night_frames", best.groupby("source", sort=False).size())
    frames.round(4).to_csv(OUT / "frame_statistics.csv", index=False)
    matches.assign(best_day_frame=matches.index.isin(best.index)).to_csv(
        OUT / "pair_matches.csv", index=False
    )
    (OUT / "frame_statistics_summary.json").write_text(
        json.dumps(
            {
                "frames": summary.reset_index().to_dict("records"),
                "pairs": pair_summary.reset_index().to_dict("records"),
            },
            indent=1,
        )
    )
    print(summary.to_string())
    print()
    print(pair_summary.to_string())


if __name__ == "__main__":
    main()
