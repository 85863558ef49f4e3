"""What limits the proposed patch pix2pix: train it on a subset of a run's training pairs, score its
test patches with the evaluation's verified count, and print one JSON line.

Usage (from the repository root, on the data folder of a run up to ``extract_patch_pairs``)::

    python docs/results/quality/patch_pix2pix_study.py DATA_ROOT [--subset all|every_2nd|half_signs]
        [--set ngf=32 ndf=32 n_epochs=3 n_epochs_decay=3 ...]

The generator is the project's ``PatchPix2Pix`` with conf/base's translation parameters, then
conf/quality's, then ``--set``; the counts use conf/base's evaluation ORB settings and tolerances,
so the night input's count equals the matching table's on the same test patches.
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

from night_pipeline.evaluation.matching import count_feature_matches, detect, make_orb
from night_pipeline.translation.registry import build_translator

CONF = Path(__file__).resolve().parents[3] / "conf"


def _params(overrides: list[str]) -> tuple[dict, dict]:
    base = yaml.safe_load((CONF / "base/parameters_translation.yml").read_text())["translation"]
    quality = yaml.safe_load((CONF / "quality/parameters_translation.yml").read_text())["translation"]
    for method, values in quality["methods"].items():
        base["methods"][method].update(values)
    for item in overrides:
        key, _, value = item.partition("=")
        base["methods"]["patch_pix2pix"][key] = yaml.safe_load(value)
    evaluation = yaml.safe_load((CONF / "base/parameters_evaluation.yml").read_text())["evaluation"]
    return base, evaluation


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
    params, evaluation = _params(args.set)
    pix2pix = params["methods"]["patch_pix2pix"]
    patches = pd.read_parquet(args.data_root / "05_model_input/patches.parquet")
    train, test = _select(patches, "train", args.subset), _select(patches, "test", "all")
    train_night, train_day = _halves(args.data_root, train["patch_id"].tolist())
    test_night, test_day = _halves(args.data_root, test["patch_id"].tolist())

    orb = make_orb(evaluation["orb"])
    tol, ransac = float(evaluation["tolerance_px"]), float(evaluation["ransac_threshold_px"])

    def verified(queries: list[np.ndarray], days: list[np.ndarray]) -> float:
        return float(
            np.mean(
                [
                    count_feature_matches(detect(q, orb), detect(d, orb), tol, ransac).aligned_matches
                    for q, d in zip(queries, days, strict=True)
                ]
            )
        )

    model = build_translator("patch_pix2pix", params["methods"]["patch_pix2pix"], seed=int(params["seed"]))
    start = time.perf_counter()
    model.fit(train_night, train_day, progress=False)
    fit_s = time.perf_counter() - start
    clahe = build_translator("clahe", params["methods"]["clahe"])
    seen = slice(0, 150)  # training pairs the generator has seen, to show over-fitting
    result = {
        "subset": args.subset,
        "set": args.set,
        "train_pairs": len(train),
        "train_signs": int(train["object_id"].nunique()),
        "test_pairs": len(test),
        "iterations": int(np.ceil(len(train) / pix2pix["batch_size"]))
        * (pix2pix["n_epochs"] + pix2pix["n_epochs_decay"]),
        "fit_s": round(fit_s),
        "test_proposed": round(verified(model.convert(test_night), test_day), 2),
        "test_night": round(verified(test_night, test_day), 2),
        "test_clahe": round(verified(clahe.convert(test_night), test_day), 2),
        "train_proposed": round(verified(model.convert(train_night[seen]), train_day[seen]), 2),
        "train_night": round(verified(train_night[seen], train_day[seen]), 2),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
