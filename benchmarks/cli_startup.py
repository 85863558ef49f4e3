"""Start-up cost of the ``kedro`` command line: this tree against a baseline commit, back to back.

Every ``kedro`` command registers the project's pipelines first, which imports every node module
and what they import. Measured, alternating the two trees each round (``--rounds``, median):
``kedro registry list`` (wall time of the whole command) and, in a fresh interpreter,
registering the pipelines alone, with the heavy libraries it left imported. The baseline runs
from a ``git worktree`` of ``--baseline`` put first on ``PYTHONPATH`` (same conf, same venv).
Writes ``benchmarks/results/cli_startup.json``.

    python benchmarks/cli_startup.py [--baseline 2634d5b] [--rounds 5]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "cli_startup.json"
HEAVY = ("torch", "torchvision", "torchmetrics", "captum", "pycolmap", "matplotlib", "scipy", "skimage")
PROBE = """
import json, sys, time
t0 = time.perf_counter()
from pathlib import Path
from kedro.framework.startup import bootstrap_project
bootstrap_project(Path.cwd())
from kedro.framework.project import pipelines
for name in sorted(pipelines):
    pipelines[name].nodes
heavy = [m for m in sys.argv[1:] if m in sys.modules]
print(json.dumps({"seconds": time.perf_counter() - t0, "heavy": heavy}))
"""


def _env(src: Path | None) -> dict:
    env = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"}
    if src is not None:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(src), os.environ.get("PYTHONPATH")]))
    return env


def _registry_list(env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "kedro", "registry", "list"],
        cwd=ROOT,
        env=env,
        check=True,
        capture_output=True,
    )
    return time.perf_counter() - t0


def _register(env: dict) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", PROBE, *HEAVY], cwd=ROOT, env=env, check=True, capture_output=True, text=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="2634d5b")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    head = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.strip()
    with tempfile.TemporaryDirectory() as tmp:
        worktree = Path(tmp) / "baseline"
        subprocess.run(
            ["git", "worktree", "add", "--detach", str(worktree), args.baseline],
            cwd=ROOT,
            check=True,
            capture_output=True,
        )
        try:
            trees = {"baseline": _env(worktree / "src"), "this tree": _env(None)}
            runs = {name: {"registry_list_s": [], "register_s": [], "heavy": None} for name in trees}
            for r in range(args.rounds):
                order = list(trees) if r % 2 == 0 else list(reversed(trees))
                for name in order:
                    runs[name]["registry_list_s"].append(_registry_list(trees[name]))
                    probe = _register(trees[name])
                    runs[name]["register_s"].append(probe["seconds"])
                    runs[name]["heavy"] = probe["heavy"]
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=ROOT, check=False)
    out = {"baseline_commit": args.baseline, "head": head, "rounds": args.rounds, "cpus": os.cpu_count()}
    for name, r in runs.items():
        out[name] = {
            "registry_list_s": statistics.median(r["registry_list_s"]),
            "register_pipelines_s": statistics.median(r["register_s"]),
            "heavy_imported": r["heavy"],
        }
    out["registry_list_ratio"] = out["baseline"]["registry_list_s"] / out["this tree"]["registry_list_s"]
    for name in trees:
        r = out[name]
        print(f"{name:>9}: kedro registry list {r['registry_list_s']:.2f} s, registering the pipelines "
              f"{r['register_pipelines_s']:.2f} s, heavy modules: {r['heavy_imported']}")
    print(f"kedro registry list: {out['registry_list_ratio']:.1f}x faster")
    RESULT.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
