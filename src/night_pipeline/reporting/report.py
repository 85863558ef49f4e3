"""The report page (no Kedro): the findings first, then a section per stage with its tables and
figures, and for a stage left out of the run, why."""

from __future__ import annotations

import html
from dataclasses import dataclass

import pandas as pd

from night_pipeline import stages
from night_pipeline.evaluation.scoring import feature_columns
from night_pipeline.reporting import summary
from night_pipeline.reporting.html import frame_table, image_tag, metrics_table, page, section

MATCHING_COLUMNS = [
    "protocol",
    "target",
    "method",
    "patches",
    "signs",
    "aligned_matches",
    "aligned_matches_ci_low",
    "aligned_matches_ci_high",
    "ransac_inliers",
    "thesis_matches",
    "thesis_reported_matches",
    "chance_aligned_matches",
    "chance_thesis_matches",
    "keypoints_query",
    "ssim",
    "psnr",
    "proposed_minus_this_mean_difference",
    "proposed_minus_this_wilcoxon_p",
]
FRAME_COLUMNS = [
    "protocol",
    "method",
    "frames",
    "aligned_matches",
    "aligned_matches_ci_low",
    "aligned_matches_ci_high",
    "ransac_inliers",
    "thesis_matches",
    "ssim",
    "psnr",
]


MAP_COLUMNS = ["protocol", "features", "traversal", "retrieval", "input", "frames", "images", "failures",
               "median_translation_m", "median_translation_m_lo", "median_translation_m_hi",
               "median_rotation_deg"]


def with_features(table: pd.DataFrame, columns: list[str], chance: bool) -> list[str]:
    """``columns`` and, after them, each configuration's counts scored beside ORB
    (``evaluation.features``: its RANSAC inliers with their interval, verified, and on patches
    its chance floor)."""
    counts = ["ransac_inliers", "ransac_inliers_ci_low", "ransac_inliers_ci_high", "aligned_matches"]
    counts += ["chance_ransac_inliers"] if chance else []
    return columns + [f"{name}_{c}" for name in feature_columns(table) for c in counts]


def _fmt(value, digits: int = 2) -> str:
    return f"{value:.{digits}f}" if isinstance(value, int | float) else "?"


def _get(d: dict, *keys, default="?"):
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return default
        d = d[k]
    return d


def _why(stage_plan: dict, gates: tuple[str, ...], otherwise: str) -> str:
    """Why a stage did not run: the first of ``gates`` the plan leaves out, with its reason."""
    reasons = stages.left_out(stage_plan)
    return next((f"{g} is left out: {reasons[g]}" for g in gates if g in reasons), otherwise)


def _left_out(title: str, stage_plan: dict, *gates: str) -> str:
    """The section of a stage that did not run, saying why."""
    why = _why(stage_plan, gates, "its inputs were not produced in this run")
    return section(title, f"Left out — {why}.", "")


@dataclass(frozen=True)
class StageResults:
    """What the report reads of each stage (``None``: the stage did not run, or was left out)."""

    ingestion_report: dict | None = None
    pairing_metrics: dict | None = None
    annotation_report: dict | None = None
    segmentation_metrics: dict | None = None
    masking_metrics: dict | None = None
    patches_report: dict | None = None
    translation_losses: dict | None = None
    translation_loss_figure: object = None
    matching_table: pd.DataFrame | None = None
    frame_matching_table: pd.DataFrame | None = None
    matching_verdict: dict | None = None
    patch_grid: object = None
    verified_counts: object = None
    example_matches: object = None
    pose_table: pd.DataFrame | None = None
    night_localization: pd.DataFrame | None = None
    map_report: dict | None = None
    map_localization: pd.DataFrame | None = None
    map_localization_figure: object = None
    pose_error_figures: dict | None = None
    saliency_figures: dict | None = None
    saliency_report: dict | None = None


def build_report(params: dict, stage_plan: dict, results: StageResults) -> str:
    """The report page (HTML text): what ran, on which data, with which profile, and its numbers."""
    r = results
    profile, data = params["profile"], params["raw_root"]
    on = f"on {data} (profile {profile})"
    sections = [
        section(
            "Ingestion",
            f"ingestion ran {on}: {_get(r.ingestion_report, 'accepted')} frames accepted, "
            f"{_get(r.ingestion_report, 'rejected')} rejected.",
            metrics_table(r.ingestion_report),
        ),
        section(
            "Pairing",
            f"pairing ran {on} against reference traversal "
            f"{_get(r.pairing_metrics, 'reference_traversal')}: share within the truth thresholds "
            f"{_get(r.pairing_metrics, 'truth', 'pipeline', 'share')} (GPS-only baseline "
            f"{_get(r.pairing_metrics, 'truth', 'gps_baseline', 'share')}).",
            metrics_table(r.pairing_metrics),
        ),
        section(
            "Annotation",
            f"annotation ran {on}: {_get(r.annotation_report, 'import', 'annotations')} "
            f"annotations on {_get(r.annotation_report, 'import', 'images')} frames, split by "
            f"{_get(r.annotation_report, 'split', 'method')}.",
            metrics_table(r.annotation_report),
        ),
    ]
    findings = [
        summary.pairing_finding(r.pairing_metrics),
        summary.detector_finding(r.segmentation_metrics),
        *summary.per_protocol(summary.matching_finding, summary.of_target(r.matching_table, "map_day"),
                              "patch", "patches"),
        *summary.per_protocol(summary.matching_finding, summary.of_target(r.matching_table, "control_day"),
                              "patch", "patches", label=", against the control day drive"),
        *summary.per_protocol(summary.matching_finding, r.frame_matching_table, "frame", "frames"),
        *summary.per_protocol(summary.map_finding, r.map_localization),
        *summary.per_protocol(summary.regressor_finding, r.night_localization),
    ]
    said = "".join(f"<li>{html.escape(f)}</li>" for f in findings if f)
    left_out = stages.left_out(stage_plan)
    if left_out:
        said += f"<li>Left out for what this drive lacks: {', '.join(left_out)}.</li>"
        items = "".join(f"<li><b>{html.escape(g)}</b> (needs {html.escape(stage_plan[g]['needs'])}): "
                        f"{html.escape(r)}</li>" for g, r in left_out.items())
        sections.insert(0, section(
            "Left out of this run",
            "This drive cannot feed every stage; each left out below says what to add.",
            f"<ul>{items}</ul>",
        ))
    sections.insert(0, section("Findings", f"what this run measured {on}",
                               f'<ul class="findings">{said}</ul>'))
    sections.append(
        section(
            "Segmentation",
            f"segmentation ran {on}; later stages use instances from "
            f"{_get(r.segmentation_metrics, 'instances_source')}. mAP per class and condition below.",
            metrics_table(r.segmentation_metrics),
        )
        if r.segmentation_metrics is not None
        else _left_out("Segmentation", stage_plan, "segmentation", "segmentation_metrics")
    )
    sections.append(
        section(
            "Masking",
            f"masking ran {on} with instances from {_get(r.masking_metrics, 'instance_source')}: "
            f"mean masked fraction {_get(r.masking_metrics, 'mean_masked_fraction')}.",
            metrics_table(r.masking_metrics),
        )
        if r.masking_metrics is not None
        else _left_out("Masking", stage_plan, "segmentation")
    )
    sections.append(
        section(
            "Patches",
            f"patches ran {on}: pairs per split {_get(r.patches_report, 'pairs_per_split')}.",
            metrics_table(r.patches_report),
        )
        if r.patches_report is not None
        else _left_out("Patches", stage_plan, "segmentation")
    )
    losses = {k: (v() if callable(v) else v) for k, v in sorted(r.translation_losses.items())}
    last = pd.DataFrame([t.iloc[-1] for t in losses.values()]) if losses else pd.DataFrame()
    sections.append(
        section(
            "Translation",
            f"translation ran {on}: methods trained {sorted(losses)}; last epoch's losses below.",
            (frame_table(last) if len(last) else "") + image_tag(r.translation_loss_figure, "loss curves"),
        )
    )
    frames_part = "<h3>Whole frames</h3>" + (
        frame_table(
            r.frame_matching_table,
            with_features(r.frame_matching_table, FRAME_COLUMNS, chance=False),
            max_rows=200,
        )
        if r.frame_matching_table is not None
        else "<p>Left out — no night test frame has a verified day pair to score against "
        "(see the pairing section).</p>"
    )
    if r.matching_table is None:
        sections.append(section(
            "Matching",
            f"evaluation ran {on} on whole frames only: "
            + _why(stage_plan, ("segmentation",), "no sign patches were cut") + ".",
            frames_part,
        ))
    else:
        sections.append(_matching_section(on, r, frames_part))
    if r.pose_table is None:
        sections.append(_left_out("Localization", stage_plan, "pose_regression", "segmentation"))
    else:
        figures = {k: (v() if callable(v) else v) for k, v in sorted((r.pose_error_figures or {}).items())}
        maps = {k: (v() if callable(v) else v) for k, v in sorted((r.saliency_figures or {}).items())}
        sections.append(
            section(
                "Localization",
                f"localization ran {on}: pose regressors trained on unmasked (UT) and masked (MT) "
                f"frames, tested on "
                f"{sorted(r.pose_table['traversal'].unique()) if 'traversal' in r.pose_table else '?'}; "
                f"night frames as they are and as each method converted them.",
                "<h3>Pose errors (UT/UT, UT/MT, MT/UT, MT/MT and baselines)</h3>"
                + frame_table(r.pose_table)
                + "<h3>Localization at night (the pose regressor)</h3>"
                + (frame_table(r.night_localization) if r.night_localization is not None else "")
                + "".join(image_tag(img, name) for name, img in figures.items())
                + "<h3>Saliency</h3>"
                + metrics_table(r.saliency_report or {})
                + "".join(image_tag(img, name) for name, img in maps.items()),
            )
        )
    if r.map_localization is None or r.map_report is None:
        sections.append(_left_out("Map localization", stage_plan, "mapping"))
    else:
        sections.append(_map_section(on, r.map_report, r.map_localization, r.map_localization_figure))
    return page(f"night_pipeline report — profile {html.escape(str(profile))}", sections)


def _verdict_said(verdict: dict) -> str:
    if verdict.get("proposed_beats_every_other_method"):
        return "the proposed method has the highest mean verified count"
    if verdict.get("best_other_verified_mean") == verdict.get("proposed_verified_mean"):
        return f"no method wins: the proposed method ties with {verdict.get('best_other_method')}"
    said = (
        f"a baseline wins: {verdict.get('best_other_method')} "
        f"({summary.rounded(verdict.get('best_other_verified_mean'))}) beats the proposed method "
        f"({summary.rounded(verdict.get('proposed_verified_mean'))})"
    )
    paired = verdict.get("proposed_minus_best_other")
    if paired:
        said += (f", paired by sign {summary.rounded(paired['mean'])} [{summary.rounded(paired['ci_low'])}, "
                 f"{summary.rounded(paired['ci_high'])}]")
    return said


def _matching_section(on: str, r: StageResults, frames_part: str) -> str:
    """The verdict is ``{protocol: verdict}``; the figures are those of the first protocol."""
    verdicts, said = r.matching_verdict, []
    map_day = summary.of_target(r.matching_table, "map_day")
    for name, verdict in (verdicts or {}).items():
        rows = map_day[map_day["protocol"] == name]
        control = verdict.get("control_day")
        said.append(f"{name.replace('_', ' ')} ({int(rows['patches'].max())} test patches of "
                    f"{int(rows['signs'].max())} signs): {_verdict_said(verdict)}"
                    + (f" (against the control day drive: {_verdict_said(control)})" if control else ""))
    return section(
        "Matching",
        f"evaluation ran {on}; " + "; ".join(said) + ".",
        "<h3>Patches (the thesis's Table 3, counted honestly), per protocol</h3>"
        + frame_table(
            r.matching_table, with_features(r.matching_table, MATCHING_COLUMNS, chance=True), max_rows=200
        )
        + metrics_table(verdicts or {})
        + image_tag(r.verified_counts, "verified counts")
        + image_tag(r.patch_grid, "patches")
        + image_tag(r.example_matches, "example matches")
        + frames_part,
    )


def _map_description(name: str, stats: dict) -> str:
    return (
        f"{name}: {stats.get('registered_frames')} frames, {stats.get('points3D')} points, mean track "
        f"length {_fmt(stats.get('mean_track_length'))}, reprojection error "
        f"{_fmt(stats.get('mean_reprojection_error_px'))} px"
    )


def _map_section(on, map_report, map_localization, map_localization_figure) -> str:
    map_columns = [c for c in map_localization.columns
                   if c in MAP_COLUMNS or c.startswith(("within_", "vs_"))]
    # one map per feature configuration (mapping.features) under "maps"; the first one's statistics
    # also at the top level (a report of one map has only those)
    maps = map_report.get("maps") or {map_report.get("features", "sift"): map_report}
    described = "; ".join(_map_description(str(name), stats) for name, stats in maps.items())
    retrievals = (
        sorted(map_localization["retrieval"].astype(str).unique())
        if "retrieval" in map_localization.columns
        else []
    )
    return section(
        "Map localization",
        f"map localization ran {on}: structure-based localization against "
        f"{'one 3-D map' if len(maps) == 1 else f'{len(maps)} 3-D maps'} of "
        f"{map_report.get('traversal')}, one per feature configuration ({described}). Each query's "
        "2-D–3-D matches come from the map's own feature configuration and its matcher (nearest "
        "neighbours with the ratio test, or LightGlue where the configuration names it; the table's "
        "features column names the map), its pose from pycolmap's LO-RANSAC PnP; retrieval: "
        f"{', '.join(retrievals) if retrievals else '?'} (oracle: the map frames nearest the true "
        "position, retrieval's share of the failures).",
        frame_table(map_localization, map_columns, max_rows=400)
        + image_tag(map_localization_figure, "cumulative errors"),
    )
