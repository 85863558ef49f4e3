"""The thesis's Table 3 counted honestly: ORB counts of every method's converted test patch (and
whole test frame) against the true day patch, the chance floor, image quality, and the tables with
intervals resampled by physical sign and the plain verdict. Tables and dicts in, tables out (no
Kedro): the ``evaluation`` pipeline's nodes call these, and so can a notebook or a study script.

Beside the thesis's ORB counts (their columns unprefixed), each ``mapping.features``
configuration named in ``evaluation.features`` other than ``orb`` (e.g. ``aliked_lightglue``) is
scored with its own extractor and matcher: columns ``<name>_matches`` (the matcher's output),
``<name>_aligned_matches`` (within the tolerance of the same position), ``<name>_ransac_inliers``
(RANSAC homography inliers), ``<name>_keypoints_query`` and, for patches, the chance floor
``<name>_chance_aligned_matches`` / ``<name>_chance_ransac_inliers`` against the same other sign's
day patch as ORB's. ``evaluation.feature_overrides.patches`` / ``.frames`` override settings of
every listed configuration there (fewer keypoints on a 128-px patch)."""

from __future__ import annotations

from functools import partial

import cv2
import numpy as np
import pandas as pd

from night_pipeline import checks
from night_pipeline.evaluation.matching import (
    OPENCV_DEFAULT_ORB,
    count_feature_matches,
    count_local_matches,
    detect,
    image_quality,
    keep_inside,
    make_orb,
)
from night_pipeline.evaluation.statistics import Resampling, grouped_bootstrap_ci, paired_comparison
from night_pipeline.frames import read_frame
from night_pipeline.mapping.features import CONFS, extract, resolve_conf
from night_pipeline.parallel import ordered_map
from night_pipeline.stages import StageSkipped
from night_pipeline.translation.compose import by_method

NIGHT_INPUT = "night_input"
COUNTS = ["thesis_matches", "aligned_matches", "ransac_inliers", "keypoints_query"]
ORB = "orb"  # in evaluation.features: the thesis's ORB counts (evaluation.orb / frame_orb), unprefixed
SCALES = ("patches", "frames")
# the per-configuration counts of the tables (frames have no chance floor)
FEATURE_COUNTS = ["ransac_inliers", "aligned_matches", "matches", "keypoints_query"]
CHANCE_COUNTS = ["chance_ransac_inliers", "chance_aligned_matches"]
# the patch table's columns, each a mean with its interval resampled by sign
TABLE_METRICS = [
    "aligned_matches",
    "ransac_inliers",
    "thesis_matches",
    "keypoints_query",
    "default_orb_thesis_matches",
    "chance_aligned_matches",
    "chance_thesis_matches",
    "ssim",
    "psnr",
    "mae",
]


def feature_confs(params: dict, scale: str) -> dict[str, dict]:
    """``{name: configuration}`` of the ``mapping.features`` configurations scored beside the
    thesis's ORB (``evaluation.features`` less ``orb``), each with ``feature_overrides[scale]``
    applied over it."""
    names = params.get("features", [ORB])
    if isinstance(names, str) or not isinstance(names, list | tuple):
        raise ValueError(f"evaluation.features must be a list of feature configuration names, got {names!r}")
    if ORB not in names:
        raise ValueError(
            f"evaluation.features {list(names)} lacks {ORB!r}: the thesis's ORB counts are always scored "
            "and listed first"
        )
    unknown = [n for n in names if n != ORB and n not in CONFS]
    if unknown or len(set(names)) != len(names):
        raise ValueError(
            f"evaluation.features {list(names)}: each name once, {ORB!r} or one of mapping.features.CONFS "
            f"{sorted(CONFS)}" + (f" (unknown: {unknown})" if unknown else "")
        )
    overrides = dict((params.get("feature_overrides") or {}).get(scale) or {})
    confs = {}
    for name in names:
        if name != ORB:
            confs[name] = resolve_conf({"base": name, **overrides})  # raises on a bad override
    return confs


def _local_scores(name: str, c, prefix: str = "") -> dict:
    """A configuration's counts as its columns (``prefix`` "chance_": against the chance floor)."""
    out = {
        f"{name}_{prefix}ransac_inliers": c.ransac_inliers,
        f"{name}_{prefix}aligned_matches": c.aligned_matches,
    }
    if not prefix:
        out.update({f"{name}_matches": c.thesis_matches, f"{name}_keypoints_query": c.keypoints_query})
    return out


def as_gray(partition) -> np.ndarray:
    """A patch or frame (or a partition's loader) as 2-D grayscale."""
    img = partition() if callable(partition) else partition
    return img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)


def _scores(query, day, chance_day, orbs, params) -> dict:
    """``orbs``, ``day`` and ``chance_day`` are dicts of detectors and their features per detector
    name ("tuned", "default")."""
    tol, thr = float(params["tolerance_px"]), float(params["ransac_threshold_px"])
    tuned = detect(query, orbs["tuned"])
    c = count_feature_matches(tuned, day["tuned"], tol, thr)
    # OpenCV's default ORB: its thesis-style and aligned counts only (no table reads its inliers)
    d = count_feature_matches(detect(query, orbs["default"]), day["default"], tol, None)
    f = count_feature_matches(tuned, chance_day["tuned"], tol, thr)
    return {
        "keypoints_query": c.keypoints_query,
        "keypoints_day": c.keypoints_reference,
        "thesis_matches": c.thesis_matches,
        "aligned_matches": c.aligned_matches,
        "ransac_inliers": c.ransac_inliers,
        "default_orb_thesis_matches": d.thesis_matches,
        "default_orb_aligned_matches": d.aligned_matches,
        "chance_thesis_matches": f.thesis_matches,
        "chance_aligned_matches": f.aligned_matches,
        "chance_ransac_inliers": f.ransac_inliers,
    }


def score_patches(
    converted_patches: dict, patch_pairs: dict, patches: pd.DataFrame, params: dict
) -> pd.DataFrame:
    """Per test patch and method (the night input included): ORB counts against the true day
    patch (thesis-style, alignment-verified, RANSAC), keypoints, the same counts against the day
    patch of another sign (the chance floor), and SSIM, PSNR and MAE. Left out (``StageSkipped``)
    when there is no test patch."""
    test = patches[patches["split"] == "test"].reset_index(drop=True)
    if test.empty:  # the data's answer (pairing verified none of the signs' night frames), not a fault
        raise StageSkipped(
            "patch_matching",
            f"patches holds no test patch ({len(patches)} patch pair(s) cut in all; see "
            "patches_report.json: a patch is cut only from a night frame pairing verified)",
        )
    methods = by_method(converted_patches)
    rng = np.random.default_rng(int(params["seed"]))
    jobs = []
    for row in test.itertuples(index=False):
        # the chance floor: the day patch of another test sign (of any sign when the test set has one)
        others = test.loc[test["object_id"] != row.object_id, "patch_id"].to_numpy()
        if not len(others):
            others = patches.loc[patches["object_id"] != row.object_id, "patch_id"].to_numpy()
        if not len(others):
            raise ValueError("the chance floor needs patches of at least two distinct signs")
        chance_id = others[rng.integers(len(others))]
        for method, items in methods.items():
            if row.patch_id not in items:
                raise KeyError(f"converted_patches has no patch {row.patch_id!r} for method {method!r}")
        jobs.append((row.patch_id, row.object_id, bool(row.true_object), chance_id))

    def inputs():  # loaded lazily here (partitions are callables of this process), scored anywhere
        for patch_id, object_id, true_object, chance_id in jobs:
            queries = {m: as_gray(items[patch_id]) for m, items in methods.items()}
            pair, chance = as_gray(patch_pairs[patch_id]), as_gray(patch_pairs[chance_id])
            yield patch_id, object_id, true_object, chance_id, pair, chance, queries

    bar = {"total": len(jobs), "desc": "scoring patches", "unit": "patch"}
    per_patch = ordered_map(
        partial(_score_patch, params=params), inputs(), workers=_workers(params), chunksize=4, progress=bar
    )
    return pd.DataFrame([r for patch_rows in per_patch for r in patch_rows])


def _score_patch(job: tuple, params: dict) -> list[dict]:
    """The rows of one test patch: the night input and every method against its day patch."""
    patch_id, object_id, true_object, chance_id, pair, chance_pair, queries = job
    orbs = {"tuned": make_orb(params["orb"]), "default": make_orb(OPENCV_DEFAULT_ORB)}
    size = pair.shape[0]
    night, day = pair[:, :size], pair[:, size:]
    chance_day = {"tuned": detect(chance_pair[:, size:], orbs["tuned"])}
    day_features = {name: detect(day, orb) for name, orb in orbs.items()}
    local = feature_confs(params, "patches")
    local_day = {name: extract(day, conf) for name, conf in local.items()}
    local_chance = {name: extract(chance_pair[:, size:], conf) for name, conf in local.items()}
    return [
        {
            "patch_id": patch_id,
            "object_id": object_id,
            # detections matching no true sign are scored too (the deployment case); the flag lets
            # the table report the true signs apart
            "true_object": true_object,
            "method": method,
            "chance_patch_id": chance_id,
            **_scores(query, day_features, chance_day, orbs, params),
            **image_quality(query, day),
            **_local_patch_scores(query, local, local_day, local_chance, params),
        }
        for method, query in {NIGHT_INPUT: night, **queries}.items()
    ]


def _local_patch_scores(query, confs: dict, day: dict, chance_day: dict, params: dict) -> dict:
    """Each configuration's counts of ``query`` against the day patch and the chance floor's."""
    tol, thr = float(params["tolerance_px"]), float(params["ransac_threshold_px"])
    out = {}
    for name, conf in confs.items():
        fq = extract(query, conf)
        out.update(_local_scores(name, count_local_matches(fq, day[name], conf, tol, thr)))
        out.update(_local_scores(name, count_local_matches(fq, chance_day[name], conf, tol, thr), "chance_"))
    return out


def _table(scores: pd.DataFrame, params: dict, group_col: str) -> pd.DataFrame:
    resampling = Resampling(int(params["bootstrap_samples"]), seed=int(params["seed"]))
    proposed = params["proposed_method"]
    reported = params.get("thesis_reported", {})
    rows = []
    order = [m for m in params["method_order"] if m in set(scores["method"])]
    order += sorted(set(scores["method"]) - set(order))
    base = (
        scores[scores["method"] == proposed].set_index("patch_id")
        if proposed in set(scores["method"])
        else None
    )
    for method in order:
        s = scores[scores["method"] == method]
        row = {"method": method, "patches": int(len(s)), "signs": int(s[group_col].nunique())}
        for m in TABLE_METRICS:
            mean, lo, hi = grouped_bootstrap_ci(s[m].to_numpy(), s[group_col].to_numpy(), resampling)
            row.update({m: mean, f"{m}_ci_low": lo, f"{m}_ci_high": hi})
        true = s[s["true_object"]]
        row["true_object_patches"] = int(len(true))
        mean, lo, hi = (
            grouped_bootstrap_ci(true["aligned_matches"].to_numpy(), true[group_col].to_numpy(), resampling)
            if len(true)
            else (np.nan,) * 3
        )
        row.update(
            {
                "true_object_aligned_matches": mean,
                "true_object_aligned_matches_ci_low": lo,
                "true_object_aligned_matches_ci_high": hi,
            }
        )
        row["thesis_reported_matches"] = reported.get(method)
        if base is not None and method != proposed:
            other = s.set_index("patch_id").loc[base.index]
            test = paired_comparison(
                base["aligned_matches"], other["aligned_matches"], base[group_col], resampling
            )
            row.update({f"proposed_minus_this_{k}": v for k, v in test.items()})
        row.update(_feature_intervals(s, group_col, resampling, chance=True))
        rows.append(row)
    return pd.DataFrame(rows)


def feature_columns(scores: pd.DataFrame) -> list[str]:
    """The configurations scored beside ORB, in the order of their columns."""
    return [
        c[: -len("_ransac_inliers")]
        for c in scores.columns
        if c.endswith("_ransac_inliers")
        and not c.startswith(("chance_", "default_orb_"))
        and "_chance_" not in c
    ]


def _feature_intervals(s: pd.DataFrame, group_col: str, resampling: Resampling, chance: bool) -> dict:
    """Each configuration's counts (means with intervals resampled by ``group_col``)."""
    row = {}
    for name in feature_columns(s):
        for m in FEATURE_COUNTS + (CHANCE_COUNTS if chance else []):
            col = f"{name}_{m}"
            mean, lo, hi = grouped_bootstrap_ci(s[col].to_numpy(), s[group_col].to_numpy(), resampling)
            row.update({col: mean, f"{col}_ci_low": lo, f"{col}_ci_high": hi})
    return row


def _markdown(table: pd.DataFrame, title: str, proposed: str) -> str:
    def ci(r, m, fmt="{:.1f}"):
        return f"{fmt.format(r[m])} [{fmt.format(r[m + '_ci_low'])}, {fmt.format(r[m + '_ci_high'])}]"

    lines = [
        f"# {title}",
        "",
        "Means over test patches with 95 % bootstrap intervals resampled by physical sign. "
        "`verified` = matches within the tolerance of the same position (pairs are pixel-aligned); "
        "`thesis-style` = our reconstruction of the thesis's count (cross-checked brute-force ORB "
        "matches); `chance` = the same counts against the day patch of another sign; `true signs` = "
        "verified, over the patches of detections matched to a labelled sign (n of them).",
        "",
        "| method | n | verified | verified, true signs (n) | RANSAC inliers | thesis-style "
        "| thesis reported | chance verified | chance thesis-style | keypoints | SSIM | PSNR (dB) "
        "| proposed − this (verified), p |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for _, r in table.iterrows():
        cmp = ""
        if "proposed_minus_this_mean_difference" in r and pd.notna(
            r.get("proposed_minus_this_mean_difference")
        ):
            cmp = (
                f"{r['proposed_minus_this_mean_difference']:+.1f} [{r['proposed_minus_this_ci_low']:+.1f}, "
                f"{r['proposed_minus_this_ci_high']:+.1f}], p={r['proposed_minus_this_wilcoxon_p']:.3g}"
            )
        reported = "" if pd.isna(r["thesis_reported_matches"]) else f"{r['thesis_reported_matches']:.1f}"
        true = ci(r, "true_object_aligned_matches") if r["true_object_patches"] else "–"
        lines.append(
            f"| {r['method']}{' (proposed)' if r['method'] == proposed else ''} | {r['patches']} | "
            f"{ci(r, 'aligned_matches')} | {true} ({r['true_object_patches']}) | "
            f"{ci(r, 'ransac_inliers')} | {ci(r, 'thesis_matches')} | "
            f"{reported} | {ci(r, 'chance_aligned_matches')} | {ci(r, 'chance_thesis_matches')} | "
            f"{r['keypoints_query']:.1f} | {ci(r, 'ssim', '{:.3f}')} | {r['psnr']:.1f} | {cmp} |"
        )
    return "\n".join(lines + _features_markdown(table, ci)) + "\n"


def _features_markdown(table: pd.DataFrame, ci) -> list[str]:
    """A table per configuration scored beside ORB (none when only ORB was)."""
    lines = []
    for name in feature_columns(table):
        lines += [
            "",
            f"## {name} (beside the thesis's ORB)",
            "",
            f"The same patches matched with `{name}`'s own extractor and matcher "
            "(`mapping.features`): `matcher` = its matches, `verified` and `RANSAC inliers` as above.",
            "",
            "| method | RANSAC inliers | verified | matcher | chance RANSAC inliers | chance verified "
            "| keypoints |",
            "|---|---|---|---|---|---|---|",
        ]
        for _, r in table.iterrows():
            lines.append(
                f"| {r['method']} | {ci(r, f'{name}_ransac_inliers')} | {ci(r, f'{name}_aligned_matches')} | "
                f"{ci(r, f'{name}_matches')} | {ci(r, f'{name}_chance_ransac_inliers')} | "
                f"{ci(r, f'{name}_chance_aligned_matches')} | {r[f'{name}_keypoints_query']:.1f} |"
            )
    return lines


def verdict(table: pd.DataFrame, proposed: str) -> dict:
    """Whether the proposed method's mean verified count beats every other method's, and whether
    its interval is clear of the night input's and of the chance floor — said plainly."""
    if proposed not in set(table["method"]):
        return {"proposed_method": proposed, "evaluated": False}
    t = table.set_index("method")
    p = t.loc[proposed]
    others = t.drop(index=proposed)
    best_other = others["aligned_matches"].idxmax() if len(others) else None
    night = t.loc[NIGHT_INPUT] if NIGHT_INPUT in t.index else None
    return {
        "proposed_method": proposed,
        "evaluated": True,
        "proposed_verified_mean": float(p["aligned_matches"]),
        "best_other_method": best_other,
        "best_other_verified_mean": float(others.loc[best_other, "aligned_matches"]) if best_other else None,
        "proposed_beats_every_other_method": bool(
            len(others) == 0 or p["aligned_matches"] > others["aligned_matches"].max()
        ),
        "interval_clear_of_night_input": bool(
            night is not None and p["aligned_matches_ci_low"] > night["aligned_matches_ci_high"]
        ),
        "interval_clear_of_chance_floor": bool(
            p["aligned_matches_ci_low"] > p["chance_aligned_matches_ci_high"]
        ),
        **_paired_with(others.loc[best_other] if best_other else None),
    }


def _paired_with(other: pd.Series | None) -> dict:
    """The proposed method minus the best other method, paired by sign (the table's
    ``proposed_minus_this_*``), and whether that interval is clear of zero."""
    if other is None or pd.isna(other.get("proposed_minus_this_ci_low")):
        return {}
    low, high = float(other["proposed_minus_this_ci_low"]), float(other["proposed_minus_this_ci_high"])
    return {
        "proposed_minus_best_other": {
            "mean": float(other["proposed_minus_this_mean_difference"]),
            "ci_low": low,
            "ci_high": high,
        },
        "paired_interval_clear_of_zero": bool(low > 0 or high < 0),
    }


def summarise_patch_scores(patch_scores: pd.DataFrame, params: dict) -> tuple[pd.DataFrame, str, dict]:
    """The matching table (a row per method), its Markdown form, and the plain verdict."""
    table = _table(patch_scores, params, "object_id")
    proposed = params["proposed_method"]
    md = _markdown(table, "Patch matching (the thesis's Table 3, counted honestly)", proposed)
    v = verdict(table, proposed)
    if v.get("evaluated"):
        if v["proposed_beats_every_other_method"]:
            md += "\nThe proposed method has the highest mean verified count.\n"
        elif v["best_other_verified_mean"] == v["proposed_verified_mean"]:
            md += (
                f"\nNo method wins: the proposed method ties with {v['best_other_method']} at "
                f"{v['proposed_verified_mean']:.1f} verified matches.\n"
            )
        else:
            md += (
                f"\n**A baseline wins**: {v['best_other_method']} has a higher mean verified count "
                f"({v['best_other_verified_mean']:.1f}) than the proposed method "
                f"({v['proposed_verified_mean']:.1f}).\n"
            )
    return table, md, v


def score_frames(
    converted_frames: dict, frame_pairs: pd.DataFrame, frame_index: pd.DataFrame, params: dict
) -> pd.DataFrame:
    """Whole frames, the thesis's first claim: counts, SSIM and PSNR between each method's
    converted night test frame and the day frame warped onto it by the pair homography. Left out
    (``StageSkipped``) when no test frame has a verified pair to score against."""
    import pathlib

    root = pathlib.Path(params["raw_root"])
    paths = frame_index.set_index("frame_id")["path"]
    pairs = frame_pairs.set_index("night_frame_id")
    methods = by_method(converted_frames, "converted_frames", "frame_id")
    # only frames with a verified day pair are scored: the frame methods also convert the queried
    # night frames pairing verified no day frame for (map_localization's), with nothing to score against
    paired = set(frame_pairs.loc[frame_pairs["status"] == "verified", "night_frame_id"])
    frame_ids = sorted(set.intersection(*[set(v) for v in methods.values()]) & paired) if methods else []
    if not frame_ids:  # the data's answer, not a fault: the report says so
        verified = int((frame_pairs["status"] == "verified").sum())
        raise StageSkipped(
            "frame_matching",
            f"no converted night test frame with a verified day pair ({verified} of {len(frame_pairs)} "
            "night frames verified by pairing; see pairing_metrics.json)",
        )
    jobs = (
        (
            fid,
            str(root / paths[fid]),
            str(root / paths[pairs.loc[fid, "day_frame_id"]]),
            np.asarray(pairs.loc[fid, "homography"], float).reshape(3, 3),
            {m: as_gray(v[fid]) for m, v in methods.items()},
        )
        for fid in frame_ids
    )
    bar = {"total": len(frame_ids), "desc": "scoring frames", "unit": "frame"}
    per_frame = ordered_map(
        partial(_score_frame, params=params), jobs, workers=_workers(params), chunksize=2, progress=bar
    )
    return pd.DataFrame([r for frame_rows in per_frame for r in frame_rows])


def _score_frame(job: tuple, params: dict) -> list[dict]:
    """The rows of one night test frame: the frame and every method's version of it against the
    day frame warped onto it (outside the warped day frame, both are blanked)."""
    fid, night_path, day_path, h, converted = job
    orb = make_orb(params["frame_orb"])
    local = feature_confs(params, "frames")
    night, day = read_frame(night_path, "gray8"), read_frame(day_path, "gray8")
    aligned_day = cv2.warpPerspective(day, h, night.shape[::-1])
    valid, crop, inside = warped_area(h, day.shape, night.shape, int(params["frame_feature_border_px"]))
    local_day = {name: keep_inside(extract(aligned_day, conf), inside) for name, conf in local.items()}
    day_orb = detect(aligned_day, orb)  # once: every method's frame is matched against it
    tol, thr = float(params["frame_tolerance_px"]), float(params["ransac_threshold_px"])
    rows = []
    for method, query in {NIGHT_INPUT: night, **converted}.items():
        q = np.where(valid, query, 0).astype(np.uint8)
        c = count_feature_matches(detect(q, orb), day_orb, tol, thr)
        rows.append(
            {
                "frame_id": fid,
                "method": method,
                "keypoints_query": c.keypoints_query,
                "thesis_matches": c.thesis_matches,
                "aligned_matches": c.aligned_matches,
                "ransac_inliers": c.ransac_inliers,
                **image_quality(q[crop], aligned_day[crop]),
                **_local_frame_scores(q, local, local_day, inside, params),
            }
        )
    return rows


def warped_area(
    h: np.ndarray, day_shape: tuple[int, int], night_shape: tuple[int, int], border: int
) -> tuple[np.ndarray, tuple[slice, slice], np.ndarray]:
    """Where the day frame warped by ``h`` covers the night frame: the mask, its bounding box (the
    crop the image measures use) and the mask eroded by ``border`` px (where learned keypoints
    are kept: away from the blanked border, an edge both images share; the image's own edges are
    not eroded)."""
    valid = cv2.warpPerspective(np.ones(day_shape, np.uint8), h, night_shape[::-1]) > 0
    ys, xs = np.nonzero(valid)
    crop = (slice(ys.min(), ys.max() + 1), slice(xs.min(), xs.max() + 1))
    kernel = np.ones((2 * border + 1,) * 2, np.uint8)
    inside = cv2.erode(valid.astype(np.uint8), kernel) > 0 if border else valid
    return valid, crop, inside


def _local_frame_scores(q, confs: dict, day: dict, inside: np.ndarray, params: dict) -> dict:
    tol, thr = float(params["frame_tolerance_px"]), float(params["ransac_threshold_px"])
    out = {}
    for name, conf in confs.items():
        fq = keep_inside(extract(q, conf), inside)
        out.update(_local_scores(name, count_local_matches(fq, day[name], conf, tol, thr)))
    return out


def summarise_frame_scores(frame_scores: pd.DataFrame, params: dict) -> pd.DataFrame:
    """A row per method: means with bootstrap intervals over test frames."""
    resampling, rows = Resampling(int(params["bootstrap_samples"]), seed=int(params["seed"])), []
    for method, s in frame_scores.groupby("method", sort=False):
        row = {"method": method, "frames": int(len(s))}
        for m in ["aligned_matches", "ransac_inliers", "thesis_matches", "ssim", "psnr", "mae"]:
            mean, lo, hi = grouped_bootstrap_ci(s[m].to_numpy(), s["frame_id"].to_numpy(), resampling)
            row.update({m: mean, f"{m}_ci_low": lo, f"{m}_ci_high": hi})
        row.update(_feature_intervals(s, "frame_id", resampling, chance=False))
        rows.append(row)
    return pd.DataFrame(rows)


def _workers(params: dict) -> int:
    return checks.workers("evaluation.workers", params.get("workers", 1))
