"""The report holds every section with its numbers, and needs nothing from the network."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
from tests.support import stage_plan_running_all

from night_pipeline import stages
from night_pipeline.pipelines.report.nodes import build_report


def _inputs():
    img = np.full((20, 30, 3), 128, np.uint8)
    matching = pd.DataFrame(
        [
            {
                "method": "night_input",
                "patches": 50,
                "signs": 12,
                "aligned_matches": 3.25,
                "aligned_matches_ci_low": 2.5,
                "aligned_matches_ci_high": 4.0,
                "thesis_matches": 41.0,
                "thesis_reported_matches": 20.8,
            },
            {
                "method": "patch_pix2pix",
                "patches": 50,
                "signs": 12,
                "aligned_matches": 17.75,
                "aligned_matches_ci_low": 15.0,
                "aligned_matches_ci_high": 20.5,
                "thesis_matches": 66.0,
                "thesis_reported_matches": 110.8,
            },
        ]
    ).assign(protocol="unseen_places", target="map_day")
    known_map = pd.DataFrame(
        [
            {"method": "night_input", "patches": 64, "signs": 16, "aligned_matches": 5.5},
            {"method": "clahe", "patches": 64, "signs": 16, "aligned_matches": 7.125},
            {"method": "patch_pix2pix", "patches": 64, "signs": 16, "aligned_matches": 6.25},
        ]
    ).assign(protocol="known_map", target="map_day")
    control = matching.assign(target="control_day", aligned_matches=[2.5, 9.875], patches=40).drop(
        columns=["aligned_matches_ci_low", "aligned_matches_ci_high"]
    )
    matching = pd.concat([matching, control, known_map], ignore_index=True)
    return {
        "params": {"profile": "quality", "raw_root": "data/01_raw/synthetic_drive"},
        "stage_plan": stage_plan_running_all(),
        "ingestion_report": {"accepted": 1234, "rejected": 7, "reasons": {"truncated image": 7}},
        "pairing_metrics": {
            "reference_traversal": "day_1",
            "truth": {"pipeline": {"share": 0.9731, "evaluated": 301}, "gps_baseline": {"share": 0.4117}},
        },
        "annotation_report": {"import": {"annotations": 5555, "images": 900}, "split": {"method": "pose"}},
        "segmentation_metrics": {
            "instances_source": "predicted",
            "models": {
                "detector": {
                    "per_condition": {
                        "night": {
                            "frames": 195,
                            "bbox": {
                                "per_class": {
                                    "traffic_sign": {"map": 0.1886, "map_50": 0.6123},
                                    "car": {"map": 0.336, "map_50": 0.7897},
                                }
                            },
                        }
                    }
                }
            },
        },
        "masking_metrics": {"instance_source": ["predicted"], "mean_masked_fraction": 0.0314},
        "patches_report": {"pairs_per_split": {"train": 1024, "test": 64}},
        "translation_losses": {
            "patch_pix2pix": lambda: pd.DataFrame({"epoch": [1, 2], "loss_G_L1": [9.5, 4.25]})
        },
        "translation_loss_figure": img,
        "matching_table": matching,
        "frame_matching_table": pd.DataFrame(
            [{"protocol": "unseen_places", "method": "global_pix2pix", "frames": 40, "aligned_matches": 88.5}]
        ),
        "matching_verdict": {
            "unseen_places": {
                "proposed_beats_every_other_method": True,
                "proposed_verified_mean": 17.75,
                "control_day": {"proposed_beats_every_other_method": True, "proposed_verified_mean": 9.875},
            },
            "known_map": {
                "proposed_beats_every_other_method": False,
                "best_other_method": "clahe",
                "best_other_verified_mean": 7.125,
                "proposed_verified_mean": 6.25,
            },
        },
        "patch_grid": img,
        "verified_counts": img,
        "example_matches": img,
        "pose_table": pd.DataFrame(
            [
                {
                    "backbone": "resnet18",
                    "combination": "UT/UT",
                    "traversal": "day_2",
                    "median_translation_m": 20.4375,
                }
            ]
        ),
        "night_localization": pd.DataFrame(
            [
                {"input": "night → patch_pix2pix", "median_translation_m": 31.0625},
                {"input": "day, same places", "median_translation_m": 5.0},  # a control, not a night input
            ]
        ).assign(protocol="unseen_places"),
        "map_report": {
            "traversal": "day_1",
            "registered_frames": 305,
            "points3D": 9539,
            "mean_track_length": 6.09,
            "mean_reprojection_error_px": 0.52,
        },
        "map_localization": pd.DataFrame(
            [
                {
                    "traversal": "night_1",
                    "retrieval": "global",
                    "input": "night → clahe",
                    "frames": 47,
                    "median_translation_m": 0.0271,
                    "within_0.5m_5deg": 0.8125,
                    "vs_night_as_is_difference": 0.6875,
                    "keypoints": 99,
                }
            ]
        ).assign(protocol="unseen_places"),
        "map_localization_figure": img,
        "pose_error_figures": {"cdf_translation": lambda: img},
        "saliency_figures": {"ut_frame0": img},
        "saliency_report": {"convergence_delta": {"position": 0.00123}},
    }


def test_every_section_opens_with_what_ran_and_carries_the_numbers():
    page = build_report(**_inputs())
    for title in (
        "Ingestion",
        "Pairing",
        "Annotation",
        "Segmentation",
        "Masking",
        "Patches",
        "Translation",
        "Matching",
        "Localization",
        "Map localization",
    ):
        assert f"<h2>{title}</h2>" in page
    assert page.count('class="ran"') == 11  # and the findings
    assert page.count("(profile quality)") == 11
    for number in (
        "1234",
        "0.9731",
        "0.4117",
        "5555",
        "0.6123",
        "0.0314",
        "1024",
        "4.25",
        "17.75",
        "20.8",
        "110.8",
        "88.5",
        "20.44",
        "31.06",
        "0.00123",
        "9539",
        "0.8125",
        "0.6875",
    ):
        assert number in page, number
    assert "the proposed method has the highest mean verified count" in page


def test_the_page_is_self_contained():
    page = build_report(**_inputs())
    assert page.count("data:image/png;base64,") == 7
    assert not re.search(r"(src|href)=\"https?://", page)
    assert "<script" not in page


def test_a_winning_baseline_is_said_plainly():
    inputs = _inputs()
    inputs["matching_verdict"]["unseen_places"] = {
        "proposed_beats_every_other_method": False,
        "best_other_method": "clahe",
        "best_other_verified_mean": 19.0,
        "proposed_verified_mean": 17.75,
    }
    page = build_report(**inputs)
    said = "unseen places (50 test patches of 12 signs): a baseline wins: clahe (19.0) "
    said += "beats the proposed method (17.8)"
    assert said in page
    assert "known map (64 test patches of 16 signs): a baseline wins: clahe (7.12) beats" in page


def test_a_drive_without_labels_or_poses_gets_each_left_out_section_with_its_reason():
    plan = stages.plan_stages(
        pd.DataFrame({"frame_id": ["n1", "d1"], "traversal": ["night", "day"]}),
        {"images": [], "annotations": []},
        pd.DataFrame({"frame_id": ["n1", "d1"], "split": ["test", "train"]}),
        map_traversal="day",
    )
    inputs = _inputs()
    inputs["stage_plan"] = plan
    for name in (
        "segmentation_metrics",
        "masking_metrics",
        "patches_report",
        "matching_table",
        "matching_verdict",
        "patch_grid",
        "verified_counts",
        "example_matches",
        "pose_table",
        "night_localization",
        "map_report",
        "map_localization",
        "map_localization_figure",
        "pose_error_figures",
        "saliency_figures",
        "saliency_report",
    ):
        inputs[name] = None
    inputs["translation_losses"] = {}
    page = build_report(**inputs)
    assert page.count("Left out — ") == 5  # segmentation, masking, patches, localization, the map
    # segmentation, masking, patches, and the matching section (whole frames only)
    assert page.count("segmentation is left out: no instance label on a training frame") == 4
    assert "pose_regression is left out: no frame has a camera pose (0 of 2)" in page
    assert "mapping is left out: no frame has a camera pose (0 of 2)" in page
    assert "<h2>Left out of this run</h2>" in page and "add camera poses in metadata.csv" in page
    assert "88.5" in page  # the whole-frame table is still there
    assert "evaluation ran on data/01_raw/synthetic_drive (profile quality) on whole frames only" in page


def test_the_page_opens_with_its_findings_rounded_and_holds_no_dotted_keys():
    page = build_report(**_inputs())
    findings = page[page.index("<h2>Findings</h2>") : page.index("<h2>Ingestion</h2>")]
    for said in (
        "Pairing finds the true day frame for 97 % of the 301 night frames (GPS alone: 41 %).",
        "night traffic sign AP50 (boxes, 195 night test frames): detector 0.61.",
        "Unseen places: On verified matches per test patch (50 patches), patch pix2pix wins with 17.8 "
        "[15.0, 20.5], ahead of night input (3.25).",
        "Unseen places, against the control day drive: On verified matches per test patch (40 patches), "
        "patch pix2pix wins with 9.88, ahead of night input (2.50).",
        "Known map: On verified matches per test patch (64 patches), clahe wins with 7.12, ahead of "
        "patch pix2pix (6.25); the night input has 5.50.",
        "On verified matches per test frame (40 frames), global pix2pix wins with 88.5.",
        "within (0.5 m, 5°), the best night input: night_1: night → clahe 0.81.",
        "best night input is night → patch_pix2pix, at a median 31.1 m (day, same places: 5.00 m).",
    ):
        assert said in findings.replace("&#x27;", "'"), said
    text = re.sub(r"<[^>]+>", " ", re.sub(r"<style.*?</style>", "", page, flags=re.S))
    assert not re.findall(r"\b[a-z_]+\.[a-z_]+\.[a-z_]+\b", text)  # nested metrics are tables
    # a mapping of per-entry mappings is one table with a row per entry
    assert "<th></th><th>share</th><th>evaluated</th>" in page


def test_the_pipeline_feeds_every_stage_result_the_report_reads_and_nothing_else():
    from dataclasses import fields

    from night_pipeline.pipelines.report.pipeline import create_pipeline
    from night_pipeline.reporting.report import StageResults

    (node,) = create_pipeline().nodes
    named = set(node._inputs) - {"params", "stage_plan"}
    assert named == {f.name for f in fields(StageResults)}
    try:
        build_report(**_inputs(), pairing_metric={})
    except TypeError as exc:
        assert "pairing_metric" in str(exc)
    else:
        raise AssertionError("a misspelt stage result must fail naming it")


def test_the_map_section_describes_every_map_and_its_own_features():
    inputs = _inputs()
    sift = inputs["map_report"]
    learned = {**sift, "registered_frames": 153, "points3D": 4321, "features": "aliked_nn_fast"}
    inputs["map_report"] = {**sift, "maps": {"sift": sift, "aliked_nn_fast": learned}}
    page = build_report(**inputs)
    ran = page.split("<h2>Map localization</h2>")[1].split("</p>")[0]
    assert "2 3-D maps of day_1" in ran
    assert "sift: 305 frames, 9539 points" in ran
    assert "aliked_nn_fast: 153 frames, 4321 points" in ran
    assert "own feature configuration and its matcher (nearest neighbours" in ran and "SIFT 2-D" not in ran
    assert "retrieval: global" in ran
    # a report of one map (no "maps") still describes it
    inputs["map_report"] = sift
    ran = build_report(**inputs).split("<h2>Map localization</h2>")[1].split("</p>")[0]
    assert "one 3-D map of day_1" in ran and "9539 points" in ran


def test_learned_feature_counts_scored_beside_orb_are_in_both_matching_tables():
    inputs = _inputs()
    learned = {
        "aliked_nn_fast_ransac_inliers": [61.25, 95.5, 7.0, 8.0, 9.0, 10.0, 11.0],
        "aliked_nn_fast_ransac_inliers_ci_low": 1.0,
        "aliked_nn_fast_ransac_inliers_ci_high": 200.0,
        "aliked_nn_fast_aligned_matches": 40.0,
        "aliked_nn_fast_chance_ransac_inliers": 3.375,
        "aliked_nn_fast_chance_aligned_matches": 2.0,
    }
    inputs["matching_table"] = inputs["matching_table"].assign(**learned)
    frames = inputs["frame_matching_table"]
    inputs["frame_matching_table"] = frames.assign(
        aliked_nn_fast_ransac_inliers=433.5,
        aliked_nn_fast_ransac_inliers_ci_low=400.0,
        aliked_nn_fast_ransac_inliers_ci_high=470.0,
        aliked_nn_fast_aligned_matches=300.0,
    )
    page = build_report(**inputs)
    patches = page.split("<h3>Patches")[1].split("<h3>Whole frames</h3>")[0]
    whole = page.split("<h3>Whole frames</h3>")[1].split("</table>")[0]
    for column in ("aliked_nn_fast_ransac_inliers", "aliked_nn_fast_chance_ransac_inliers"):
        assert f"<th>{column}</th>" in patches
    assert "95.5" in patches and "3.375" in patches
    assert "<th>aliked_nn_fast_ransac_inliers</th>" in whole and "433.5" in whole
    # frames have no chance floor: no such column is asked for
    assert "chance" not in whole
