"""A second ``kedro run`` with nothing changed, this tree against a baseline commit, back to back.

Two copies of the project (``conf/`` and ``pyproject.toml`` of this checkout), each with the
``src/`` of one tree — ``kedro run`` puts a project's own ``src`` first on the path — run the
whole ``__default__`` of ``--env`` once, then alternate no-op runs (``--rounds``, median of the
command's wall time). Each copy keeps its own manifest, as a user's project would. Writes
``benchmarks/results/noop_run.json``.

    python benchmarks/noop_run.py [--baseline eae0f81] [--env test] [--rounds 5]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "noop_run.json"
ENV = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"}


def _project(dest: Path, src: Path) -> Path:
    shutil.copytree(ROOT / "conf", dest / "conf", ignore=shutil.ignore_patterns("local"))
    (dest / "conf" / "local").mkdir()
    shutil.copy(ROOT / "pyproject.toml", dest)
    shutil.copytree(src, dest / "src", ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def _kedro_run(project: Path, env: str) -> tuple[float, str]:
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "kedro", "run", "--env", env], cwd=project, env=ENV,
                          check=True, capture_output=True, text=True)
    return time.perf_counter() - t0, done.stdout + done.stderr


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", default="eae0f81")
    parser.add_argument("--env", default="test")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()
    with tempfile.TemporaryDirectory() as tmp:
        worktree = Path(tmp) / "baseline"
        subprocess.run(["git", "worktree", "add", "--detach", str(worktree), args.baseline], cwd=ROOT,
                       check=True, capture_output=True)
        try:
            trees = {"baseline": _project(Path(tmp) / "baseline_project", worktree / "src"),
                     "this tree": _project(Path(tmp) / "this_project", ROOT / "src")}
            for project in trees.values():
                _kedro_run(project, args.env)  # the run a no-op follows
            walls: dict[str, list[float]] = {name: [] for name in trees}
            for r in range(args.rounds):
                for name in trees if r % 2 == 0 else reversed(list(trees)):
                    wall, log = _kedro_run(trees[name], args.env)
                    if "Nothing to run" not in log:
                        raise SystemExit(f"{name}: the second run was not a no-op:\n{log[-2000:]}")
                    walls[name].append(wall)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=ROOT, check=False)
    out = {"baseline_commit": args.baseline, "head": head, "env": args.env, "rounds": args.rounds,
           "cpus": os.cpu_count(), **{f"{name} noop_s": statistics.median(w) for name, w in walls.items()},
           "all_s": walls}
    out["ratio"] = out["baseline noop_s"] / out["this tree noop_s"]
    print(f"no-op kedro run --env {args.env}: baseline {out['baseline noop_s']:.2f} s, this tree "
          f"{out['this tree noop_s']:.2f} s ({out['ratio']:.2f}x)")
    RESULT.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
