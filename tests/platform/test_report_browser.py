"""The report as a person sees it: built from the committed conf/quality results (its widest
tables), opened in headless Chromium (Debian's package, driven by playwright) at a 1400 px
viewport. The page is no wider than the window, and shows no flattened ``a.b.c`` key."""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from tests.support import CHROMIUM, CHROMIUM_FLAGS, stage_plan_running_all

from night_pipeline.pipelines.report.nodes import build_report

QUALITY = Path(__file__).resolve().parents[2] / "docs" / "results" / "quality"
PROTOCOLS = QUALITY / "protocols"  # the run with both evaluation protocols: its stacked tables

pytestmark = pytest.mark.skipif(not CHROMIUM.exists(), reason="Debian's chromium is not installed (.ci/run)")


def _quality_report() -> str:
    def js(name):
        return json.loads((QUALITY / name).read_text())

    def csv(name):
        return pd.read_csv(QUALITY / name)

    def stacked(name):  # the protocol run's table where that run made it, else the earlier run's
        return pd.read_csv(PROTOCOLS / name if (PROTOCOLS / name).is_file() else QUALITY / name)

    figure = np.full((300, 900, 3), 200, np.uint8)
    return build_report(
        params={"profile": "quality", "raw_root": "data/01_raw/synthetic_drive"},
        stage_plan=stage_plan_running_all(),
        ingestion_report=js("ingestion_report.json"),
        pairing_metrics=js("pairing_metrics.json"),
        annotation_report={"import": {"annotations": 1, "images": 1}, "split": {"method": "pose"}},
        segmentation_metrics=js("segmentation_metrics.json"),
        masking_metrics=js("masking_metrics.json"),
        patches_report=js("patches_report.json"),
        translation_losses={},
        translation_loss_figure=figure,
        matching_table=stacked("matching_table.csv"),
        frame_matching_table=stacked("frame_matching_table.csv"),
        matching_verdict=json.loads((PROTOCOLS / "matching_verdict.json").read_text()),
        patch_grid=figure,
        verified_counts=figure,
        example_matches=figure,
        pose_table=csv("pose_table.csv"),
        night_localization=stacked("night_localization.csv"),
        map_report=js("map_report.json"),
        map_localization=stacked("map_localization.csv"),
        map_localization_figure=figure,
        pose_error_figures={},
        saliency_figures={},
        saliency_report={},
    )


def test_the_report_fits_a_1400_px_window_and_reads_as_tables(tmp_path):
    playwright = pytest.importorskip("playwright.sync_api")
    html_file = tmp_path / "report.html"
    html_file.write_text(_quality_report())
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_FLAGS)
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.route(
                "**/*",
                lambda route: route.continue_() if route.request.url.startswith("file:") else route.abort(),
            )  # nothing is fetched: the page is self-contained
            page.goto(html_file.as_uri(), wait_until="load")
            width = page.evaluate("document.documentElement.scrollWidth")
            text = page.inner_text("body")
            tables = page.locator("table").count()
            shot = tmp_path / "report.png"
            page.screenshot(path=str(shot), full_page=False)
        finally:
            browser.close()
    assert width <= 1400
    assert not re.findall(r"\b[a-z_]+\.[a-z_]+\.[a-z_]+\b", text), "flattened keys on the page"
    assert "Pairing finds the true day frame for" in text and "night traffic sign AP50" in text
    assert tables >= 20
    assert shot.stat().st_size > 20_000
    keep = os.environ.get("NIGHT_PIPELINE_REPORT_SCREENSHOT")  # optional: where to keep a copy
    if keep:
        shutil.copy(shot, keep)
