"""Independent nodes side by side: ``kedro run --full --pipelines <stages>`` with the incremental
runner's ``workers=1`` (one node after another) against ``workers=2``, alternating, on a project
folder that has run the stages' upstream already (e.g. a finished ``conf/base`` run). Each round
also checks that both runs made the same artefacts, byte for byte. Writes
``benchmarks/results/node_parallelism.json``.

    python benchmarks/node_parallelism.py --project /path/to/run [--env local] \\
        [--pipelines localization,night_localization] [--rounds 2]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "node_parallelism.json"
VOLATILE = {"run_timings.csv", "map_report.json"}  # wall times inside


def _artefacts(data: Path, since: float) -> dict[str, str]:
    return {str(p.relative_to(data)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(data.rglob("*")) if p.is_file() and p.stat().st_mtime >= since
            and ".incremental" not in p.parts and p.name not in VOLATILE}


def _run(project: Path, env: str, pipelines: str, workers: int) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "kedro", "run", "--env", env, "--pipelines", pipelines, "--full",
                    "--runner-params", f"workers={workers}"], cwd=project, check=True, capture_output=True,
                   env={**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"})
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--project", type=Path, required=True)
    parser.add_argument("--env", default="local", help="Kedro environment (local: conf/base as `kedro run`)")
    parser.add_argument("--data", default=None, help="the run's data root (default: <project>/data)")
    parser.add_argument("--pipelines", default="localization,night_localization")
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    data = Path(args.data) if args.data else args.project / "data"
    walls: dict[int, list[float]] = {1: [], 2: []}
    made: dict[int, dict[str, str]] = {}
    for r in range(args.rounds):
        for workers in (1, 2) if r % 2 == 0 else (2, 1):
            since = time.time() - 1
            walls[workers].append(_run(args.project, args.env, args.pipelines, workers))
            made[workers] = _artefacts(data, since)
        differ = sorted(k for k in made[1].keys() | made[2].keys() if made[1].get(k) != made[2].get(k))
        if differ:
            raise SystemExit(f"round {r}: workers=1 and workers=2 made different artefacts: {differ[:10]}")
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()
    out = {
        "head": head, "env": args.env, "pipelines": args.pipelines, "rounds": args.rounds,
        "cpus": os.cpu_count(), "artefacts_compared": len(made[1]), "identical": True,
        "workers_1_s": statistics.median(walls[1]), "workers_2_s": statistics.median(walls[2]),
        "all_s": {str(k): v for k, v in walls.items()},
    }
    out["speedup"] = out["workers_1_s"] / out["workers_2_s"]
    print(f"{args.pipelines} on {args.env}: workers=1 {out['workers_1_s']:.1f} s, workers=2 "
          f"{out['workers_2_s']:.1f} s ({out['speedup']:.2f}x), {len(made[1])} artefacts identical")
    RESULT.write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
