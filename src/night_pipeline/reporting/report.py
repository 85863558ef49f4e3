"""The report page (no Kedro): the findings first, then a section per stage with its tables and
figures, and for a stage left out of the run, why."""

from __future__ import annotations

import html

import pandas as pd

from night_pipeline import stages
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


MAP_COLUMNS = ["protocol", "traversal", "retrieval", "input", "frames", "failures", "median_translation_m",
               "median_translation_m_lo", "median_translation_m_hi", "median_rotation_deg"]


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


def build_report(  # noqa: PLR0913  (one input per stage's result)
    params: dict,
    stage_plan: dict,
    ingestion_report: dict,
    pairing_metrics: dict,
    annotation_report: dict,
    segmentation_metrics: dict,
    masking_metrics: dict,
    patches_report: dict,
    translation_losses: dict,
    translation_loss_figure: object,
    matching_table: pd.DataFrame,
    frame_matching_table: pd.DataFrame,
    matching_verdict: dict,
    patch_grid: object,
    verified_counts: object,
    example_matches: object,
    pose_table: pd.DataFrame,
    night_localization: pd.DataFrame,
    map_report: dict,
    map_localization: pd.DataFrame,
    map_localization_figure: object,
    pose_error_figures: dict,
    saliency_figures: dict,
    saliency_report: dict,
) -> str:
    """The report page (HTML text): what ran, on which data, with which profile, and its numbers."""
    profile, data = params["profile"], params["raw_root"]
    on = f"on {data} (profile {profile})"
    sections = [
        section(
            "Ingestion",
            f"ingestion ran {on}: {_get(ingestion_report, 'accepted')} frames accepted, "
            f"{_get(ingestion_report, 'rejected')} rejected.",
            metrics_table(ingestion_report),
        ),
        section(
            "Pairing",
            f"pairing ran {on} against reference traversal "
            f"{_get(pairing_metrics, 'reference_traversal')}: share within the truth thresholds "
            f"{_get(pairing_metrics, 'truth', 'pipeline', 'share')} (GPS-only baseline "
            f"{_get(pairing_metrics, 'truth', 'gps_baseline', 'share')}).",
            metrics_table(pairing_metrics),
        ),
        section(
            "Annotation",
            f"annotation ran {on}: {_get(annotation_report, 'import', 'annotations')} "
            f"annotations on {_get(annotation_report, 'import', 'images')} frames, split by "
            f"{_get(annotation_report, 'split', 'method')}.",
            metrics_table(annotation_report),
        ),
    ]
    findings = [
        summary.pairing_finding(pairing_metrics),
        summary.detector_finding(segmentation_metrics),
        *summary.per_protocol(summary.matching_finding, summary.of_target(matching_table, "map_day"),
                              "patch", "patches"),
        *summary.per_protocol(summary.matching_finding, summary.of_target(matching_table, "control_day"),
                              "patch", "patches", label=", against the control day drive"),
        *summary.per_protocol(summary.matching_finding, frame_matching_table, "frame", "frames"),
        *summary.per_protocol(summary.map_finding, map_localization),
        *summary.per_protocol(summary.regressor_finding, night_localization),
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
            f"{_get(segmentation_metrics, 'instances_source')}. mAP per class and condition below.",
            metrics_table(segmentation_metrics),
        )
        if segmentation_metrics is not None
        else _left_out("Segmentation", stage_plan, "segmentation", "segmentation_metrics")
    )
    sections.append(
        section(
            "Masking",
            f"masking ran {on} with instances from {_get(masking_metrics, 'instance_source')}: "
            f"mean masked fraction {_get(masking_metrics, 'mean_masked_fraction')}.",
            metrics_table(masking_metrics),
        )
        if masking_metrics is not None
        else _left_out("Masking", stage_plan, "segmentation")
    )
    sections.append(
        section(
            "Patches",
            f"patches ran {on}: pairs per split {_get(patches_report, 'pairs_per_split')}.",
            metrics_table(patches_report),
        )
        if patches_report is not None
        else _left_out("Patches", stage_plan, "segmentation")
    )
    losses = {k: (v() if callable(v) else v) for k, v in sorted(translation_losses.items())}
    last = pd.DataFrame([t.iloc[-1] for t in losses.values()]) if losses else pd.DataFrame()
    sections.append(
        section(
            "Translation",
            f"translation ran {on}: methods trained {sorted(losses)}; last epoch's losses below.",
            (frame_table(last) if len(last) else "") + image_tag(translation_loss_figure, "loss curves"),
        )
    )
    frames_part = "<h3>Whole frames</h3>" + (
        frame_table(frame_matching_table, FRAME_COLUMNS, max_rows=200)
        if frame_matching_table is not None
        else "<p>Left out — no night test frame has a verified day pair to score against "
        "(see the pairing section).</p>"
    )
    if matching_table is None:
        sections.append(section(
            "Matching",
            f"evaluation ran {on} on whole frames only: "
            + _why(stage_plan, ("segmentation",), "no sign patches were cut") + ".",
            frames_part,
        ))
    else:
        sections.append(_matching_section(on, matching_table, matching_verdict, frames_part,
                                          verified_counts, patch_grid, example_matches))
    if pose_table is None:
        sections.append(_left_out("Localization", stage_plan, "pose_regression", "segmentation"))
    else:
        figures = {k: (v() if callable(v) else v) for k, v in sorted((pose_error_figures or {}).items())}
        maps = {k: (v() if callable(v) else v) for k, v in sorted((saliency_figures or {}).items())}
        sections.append(
            section(
                "Localization",
                f"localization ran {on}: pose regressors trained on unmasked (UT) and masked (MT) "
                f"frames, tested on "
                f"{sorted(pose_table['traversal'].unique()) if 'traversal' in pose_table else '?'}; "
                f"night frames as they are and as each method converted them.",
                "<h3>Pose errors (UT/UT, UT/MT, MT/UT, MT/MT and baselines)</h3>"
                + frame_table(pose_table)
                + "<h3>Localization at night (the pose regressor)</h3>"
                + (frame_table(night_localization) if night_localization is not None else "")
                + "".join(image_tag(img, name) for name, img in figures.items())
                + "<h3>Saliency</h3>"
                + metrics_table(saliency_report or {})
                + "".join(image_tag(img, name) for name, img in maps.items()),
            )
        )
    if map_localization is None or map_report is None:
        sections.append(_left_out("Map localization", stage_plan, "mapping"))
    else:
        sections.append(_map_section(on, map_report, map_localization, map_localization_figure))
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


def _matching_section(on, matching_table, verdicts, frames_part, verified_counts, patch_grid,
                      example_matches) -> str:
    """``verdicts`` is ``{protocol: verdict}``; the figures are those of the first protocol."""
    said = []
    map_day = summary.of_target(matching_table, "map_day")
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
        + frame_table(matching_table, MATCHING_COLUMNS, max_rows=200)
        + metrics_table(verdicts or {})
        + image_tag(verified_counts, "verified counts")
        + image_tag(patch_grid, "patches")
        + image_tag(example_matches, "example matches")
        + frames_part,
    )


def _map_section(on, map_report, map_localization, map_localization_figure) -> str:
    map_columns = [c for c in map_localization.columns
                   if c in MAP_COLUMNS or c.startswith(("within_", "vs_"))]
    return section(
        "Map localization",
        f"map localization ran {on}: structure-based localization against a 3-D map of "
        f"{map_report.get('traversal')} "
        f"({map_report.get('registered_frames')} frames, {map_report.get('points3D')} points, mean track "
        f"length {_fmt(map_report.get('mean_track_length'))}, reprojection error "
        f"{_fmt(map_report.get('mean_reprojection_error_px'))} px): SIFT 2-D–3-D matches and "
        "pycolmap's LO-RANSAC PnP; global retrieval over the whole map, and oracle retrieval (the map "
        "frames nearest the true position) beside it.",
        frame_table(map_localization, map_columns, max_rows=400)
        + image_tag(map_localization_figure, "cumulative errors"),
    )
