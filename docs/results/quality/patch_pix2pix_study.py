"""What limits the proposed patch pix2pix: train it on a subset of a run's training pairs, score its
test patches with the evaluation's verified count, and print one JSON line.

Usage (from the repository root, on the data folder of a run up to ``extract_patch_pairs``)::

    python docs/results/quality/patch_pix2pix_study.py DATA_ROOT [--subset all|every_2nd|half_signs]
        [--set ngf=32 ndf=32 n_epochs=3 n_epochs_decay=3 ...]

The generator is the project's ``PatchPix2Pix`` with conf/quality's translation parameters, then
``--set``; the counts use conf/quality's evaluation ORB settings and tolerances, so the night
input's count equals the matching table's on the same test patches.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import yaml
from kedro.config import OmegaConfigLoader

from night_pipeline.evaluation.matching import Features, count_feature_matches, detect, make_orb
from night_pipeline.settings import CONFIG_LOADER_ARGS
from night_pipeline.translation.registry import build_translator

CONF = Path(__file__).resolve().parents[3] / "conf"


def _params(overrides: list[str]) -> dict:
    """conf/quality's parameters as ``kedro run --env quality`` reads them, with ``--set`` on top."""
    params = OmegaConfigLoader(str(CONF), env="quality", **CONFIG_LOADER_ARGS)["parameters"]
    for item in overrides:
        key, _, value = item.partition("=")
        params["translation"]["methods"]["patch_pix2pix"][key] = yaml.safe_load(value)
    return params


def _select(patches: pd.DataFrame, split: str, subset: str) -> pd.DataFrame:
    rows = patches[patches["split"] == split]
    if split != "train" or subset == "all":
        return rows
    if subset == "every_2nd":  # the same signs, half of the frames each is seen in
        by_sign = rows.sort_values(["object_id", "night_frame_id"]).groupby("object_id")
        return by_sign.nth(slice(None, None, 2))
    if subset == "half_signs":  # half of the signs, every frame they are seen in
        signs = np.random.RandomState(0).permutation(sorted(rows["object_id"].unique()))
        return rows[rows["object_id"].isin(set(signs[: len(signs) // 2]))]
    raise ValueError(f"--subset {subset!r}: use all, every_2nd or half_signs")


def _halves(root: Path, ids: list[str]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    pairs = [
        cv2.imread(str(root / "05_model_input/patch_pairs" / f"{i}.png"), cv2.IMREAD_GRAYSCALE) for i in ids
    ]
    half = pairs[0].shape[1] // 2
    return [p[:, :half] for p in pairs], [p[:, half:] for p in pairs]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data_root", type=Path)
    parser.add_argument("--subset", default="all")
    parser.add_argument("--set", nargs="*", default=[], help="patch_pix2pix parameters, key=value")
    args = parser.parse_args()
    params = _params(args.set)
    translation, evaluation = params["translation"], params["evaluation"]
    pix2pix = translation["methods"]["patch_pix2pix"]
    patches = pd.read_parquet(args.data_root / "05_model_input/patches.parquet")
    train, test = _select(patches, "train", args.subset), patches[patches["split"] == "test"]
    train_night, train_day = _halves(args.data_root, train["patch_id"].tolist())
    test_night, test_day = _halves(args.data_root, test["patch_id"].tolist())

    orb = make_orb(evaluation["orb"])
    tol, ransac = float(evaluation["tolerance_px"]), float(evaluation["ransac_threshold_px"])

    seen = slice(0, 150)  # training pairs the generator has seen, to show over-fitting
    # the day patches' features, detected once for every query they are scored against
    test_day_features = [detect(d, orb) for d in test_day]
    seen_day_features = [detect(d, orb) for d in train_day[seen]]

    def verified(queries: list[np.ndarray], days: list[Features]) -> float:
        counts = [
            count_feature_matches(detect(q, orb), d, tol, ransac).aligned_matches
            for q, d in zip(queries, days, strict=True)
        ]
        return float(np.mean(counts))

    model = build_translator("patch_pix2pix", pix2pix, seed=int(translation["seed"]))
    start = time.perf_counter()
    model.fit(train_night, train_day, progress=False)
    fit_s = time.perf_counter() - start
    clahe = build_translator("clahe", translation["methods"]["clahe"])
    result = {
        "subset": args.subset,
        "set": args.set,
        "train_pairs": len(train),
        "train_signs": int(train["object_id"].nunique()),
        "test_pairs": len(test),
        "iterations": int(np.ceil(len(train) / pix2pix["batch_size"]))
        * (pix2pix["n_epochs"] + pix2pix["n_epochs_decay"]),
        "fit_s": round(fit_s),
        "test_proposed": round(verified(model.convert(test_night), test_day_features), 2),
        "test_night": round(verified(test_night, test_day_features), 2),
        "test_clahe": round(verified(clahe.convert(test_night), test_day_features), 2),
        "train_proposed": round(verified(model.convert(train_night[seen]), seen_day_features), 2),
        "train_night": round(verified(train_night[seen], seen_day_features), 2),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
