"""The evaluation's scoring of patches and frames, this tree against a baseline commit, back to back.

On a project folder whose evaluation inputs exist (a conf/quality run's ``converted_patches``,
``patch_pairs``, ``patches``, ``converted_frames``, ``frame_pairs``), each tree (a ``git worktree``
of ``--baseline``, and this checkout) scores the same ``--patches`` test patches and ``--frames``
test frames of ``--protocol`` in a fresh process on one core (``evaluation.workers`` 1; the
pipeline runs two such workers), after scoring two of each to build the models; rounds alternate
the order. Reports process CPU seconds a test patch and a frame (medians), the ratios, and
whether both trees wrote identical rows (every column but the learned ones, which may move by a
float32 ulp). Writes ``benchmarks/results/evaluation_scoring.json``.

    python benchmarks/evaluation_scoring.py --project /path/to/quality/run [--baseline 3251e2a] \\
        [--protocol unseen_places] [--patches 30] [--frames 6] [--rounds 2]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "evaluation_scoring.json"

# run in the project folder with the tree's src first on the path: times the two scorings
CHILD = r"""
import json, pickle, sys, time
from night_pipeline.evaluation import scoring  # this tree's, before the session adds the project's src
from pathlib import Path
from kedro.framework.session import KedroSession
from kedro.framework.startup import bootstrap_project

protocol, n_patches, n_frames, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
bootstrap_project(Path("."))
with KedroSession.create(project_path=Path("."), env=sys.argv[5]) as session:
    catalog = session.load_context().catalog
    load = catalog.load
    converted, pairs = load(f"{protocol}.converted_patches"), load(f"{protocol}.patch_pairs")
    patches, frames = load(f"{protocol}.patches"), load(f"{protocol}.converted_frames")
    frame_pairs, index = load("frame_pairs"), load("frame_index")
    params = {**load("params:evaluation"), "workers": 1}
test = patches[patches["split"] == "test"]
other = patches[patches["split"] != "test"]
import pandas as pd
def patch_subset(ids):
    return pd.concat([other, test[test["patch_id"].isin(ids)]])
verified = set(frame_pairs.loc[frame_pairs["status"] == "verified", "night_frame_id"])
by_frame = {}
for key, value in frames.items():
    by_frame.setdefault(key.split("/")[-1], {})[key] = value
ids = [f for f in sorted(by_frame) if f in verified]
def frame_subset(fids):
    return {k: v for f in fids for k, v in by_frame[f].items()}
scoring.score_patches(converted, pairs, patch_subset(set(test["patch_id"][:2])), params)  # builds the models
scoring.score_frames(frame_subset(ids[:2]), frame_pairs, index, params)
t = time.process_time()
p = scoring.score_patches(converted, pairs, patch_subset(set(test["patch_id"][2:2 + n_patches])), params)
patch_s = (time.process_time() - t) / n_patches
t = time.process_time()
f = scoring.score_frames(frame_subset(ids[2:2 + n_frames]), frame_pairs, index, params)
frame_s = (time.process_time() - t) / n_frames
pickle.dump({"patch_s": patch_s, "frame_s": frame_s, "patches": p, "frames": f}, open(out, "wb"))
"""


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--project", required=True, type=Path)
    parser.add_argument("--env", default="quality")
    parser.add_argument("--baseline", default="3251e2a")
    parser.add_argument("--protocol", default="unseen_places")
    parser.add_argument("--patches", type=int, default=30)
    parser.add_argument("--frames", type=int, default=6)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()

    import pandas as pd

    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True, check=True).stdout.strip()
    with tempfile.TemporaryDirectory() as scratch:
        tmp = Path(scratch)
        worktree = tmp / "baseline"
        subprocess.run(["git", "worktree", "add", "-f", "--detach", str(worktree), args.baseline], cwd=ROOT,
                       check=True, capture_output=True)
        trees = {"baseline": worktree / "src", "this tree": ROOT / "src"}
        script = tmp / "child.py"
        script.write_text(CHILD)
        runs: dict[str, list[dict]] = {k: [] for k in trees}
        try:
            for r in range(args.rounds):
                for name in (list(trees) if r % 2 == 0 else list(trees)[::-1]):
                    out = tmp / f"{name.replace(' ', '_')}_{r}.pkl"
                    env = {**os.environ, "PYTHONPATH": str(trees[name]), "KEDRO_DISABLE_TELEMETRY": "true"}
                    subprocess.run([sys.executable, str(script), args.protocol, str(args.patches),
                                    str(args.frames), str(out), args.env], cwd=args.project, env=env,
                                   check=True, capture_output=True)
                    runs[name].append(pd.read_pickle(out))
                    print(f"round {r} {name}: {runs[name][-1]['patch_s']:.3f} CPU-s a patch, "
                          f"{runs[name][-1]['frame_s']:.3f} a frame", flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=ROOT, check=False)

    def median(name: str, key: str) -> float:
        return statistics.median(run[key] for run in runs[name])

    def same(key: str) -> bool:
        a, b = runs["baseline"][0][key], runs["this tree"][0][key]
        cols = [c for c in a.columns if not c.startswith(("aliked", "disk"))]
        return a[cols].reset_index(drop=True).equals(b[cols].reset_index(drop=True))

    def learned_unchanged(key: str) -> float:
        a, b = runs["baseline"][0][key], runs["this tree"][0][key]
        cols = [c for c in a.columns if c.startswith(("aliked", "disk"))]
        return float((a[cols].to_numpy() == b[cols].to_numpy()).mean()) if cols else 1.0

    result = {
        "project_env": args.env, "protocol": args.protocol, "baseline": args.baseline, "head": head,
        "test_patches": args.patches, "frames": args.frames, "rounds": args.rounds, "workers": 1,
        "cpu_s_per_test_patch": {k: median(k, "patch_s") for k in trees},
        "cpu_s_per_frame": {k: median(k, "frame_s") for k in trees},
        "patch_speedup": median("baseline", "patch_s") / median("this tree", "patch_s"),
        "frame_speedup": median("baseline", "frame_s") / median("this tree", "frame_s"),
        "identical_rows_but_learned_columns": {"patches": same("patches"), "frames": same("frames")},
        "learned_values_unchanged_share": {"patches": learned_unchanged("patches"),
                                           "frames": learned_unchanged("frames")},
        "all": {k: [{"patch_s": r["patch_s"], "frame_s": r["frame_s"]} for r in v] for k, v in runs.items()},
    }
    RESULT.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps({k: result[k] for k in ("patch_speedup", "frame_speedup",
                                             "identical_rows_but_learned_columns",
                                             "learned_values_unchanged_share")}))


if __name__ == "__main__":
    main()
