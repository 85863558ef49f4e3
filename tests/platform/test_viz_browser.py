"""`kedro viz build`, served on 127.0.0.1 and opened in headless Chromium (Debian's package,
driven by playwright; no browser is downloaded): the flowchart shows every task node of
``__default__``, and a screenshot is saved."""

from __future__ import annotations

import functools
import http.server
import os
import shutil
import subprocess
import sys
import threading

import pytest
from kedro.framework.project import configure_project
from tests.support import CHROMIUM, CHROMIUM_FLAGS

from night_pipeline.pipeline_registry import register_pipelines

pytestmark = pytest.mark.skipif(not CHROMIUM.exists(), reason="Debian's chromium is not installed (.ci/run)")


@pytest.fixture(scope="module")
def viz_site(tmp_path_factory, project_copier):
    project = project_copier(tmp_path_factory.mktemp("viz_project"))
    env = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"}
    done = subprocess.run([sys.executable, "-m", "kedro", "viz", "build"], cwd=project, env=env,
                          capture_output=True, text=True, timeout=180, check=False)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    site = project / "build"
    assert (site / "index.html").is_file() and (site / "api" / "main").is_file()
    return site


@pytest.fixture
def served(viz_site):
    handler = functools.partial(_QuietHandler, directory=str(viz_site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


def test_the_flowchart_shows_every_task_node_of_default(served, tmp_path):
    playwright = pytest.importorskip("playwright.sync_api")
    configure_project("night_pipeline")
    expected = len(register_pipelines()["__default__"].nodes)
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_FLAGS)
        try:
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            # nothing leaves 127.0.0.1 (fonts, telemetry)
            page.route("**/*", lambda route: route.continue_() if route.request.url.startswith(served)
                       else route.abort())
            # modular pipelines (namespaces) expanded, so each task is drawn on its own
            page.goto(f"{served}/?pid=__default__&expandAllPipelines=true", wait_until="load")
            page.wait_for_selector(".pipeline-node--task", timeout=60_000)
            try:
                page.wait_for_function(
                    f"document.querySelectorAll('.pipeline-node--task').length >= {expected}", timeout=60_000
                )
            except playwright.TimeoutError:
                pass  # the assertion below says how many were drawn
            page.wait_for_timeout(500)  # let the layout settle before the count and the picture
            shown = page.locator(".pipeline-node--task").count()
            shot = tmp_path / "flowchart.png"
            page.screenshot(path=str(shot), full_page=True)
        finally:
            browser.close()
    assert shown == expected
    assert shot.stat().st_size > 10_000
    keep = os.environ.get("NIGHT_PIPELINE_SCREENSHOT")  # optional: where to keep a copy
    if keep:
        shutil.copy(shot, keep)
