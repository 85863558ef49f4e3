"""Mutation testing of the code behind the README's figures, one place at a time (mutmut 3).

Each place is a few source files and the tests that pin them. The script exports the committed
tree (``git archive HEAD``: what is tested is what is committed, whatever another edit in the
working tree holds) into a temporary folder, narrows ``[tool.mutmut]`` there to the place, runs
``mutmut run``, and writes every survivor (its name, diff and, carried over from the last report
where the same mutant survived, why it changes no committed figure) to
``benchmarks/results/mutation_survivors.json``; the places not rerun keep their last entry.

    python benchmarks/mutation_testing.py                       # every place, 2 workers
    python benchmarks/mutation_testing.py evaluation stages_protocols --workers 2
    python benchmarks/mutation_testing.py mapping_evaluate --max-minutes 15

A survivor is a mutant no test of its place fails on. Each one either changes a committed figure
(then a known-answer test must pin it: add the test and rerun the place) or is explained in the
JSON's ``why`` (equivalent code, a message's wording, a default every caller overrides, ...).
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "mutation_survivors.json"
PKG = "src/night_pipeline"

# place: (files mutated, tests run against each mutant). The mapping package is split by module:
# its tests build pycolmap maps, so one place per module keeps a run within minutes on 2 cores.
PLACES: dict[str, tuple[list[str], list[str]]] = {
    # evaluation/ by module: all three at once are 2,152 mutants, over 30 minutes on 2 shared cores
    "evaluation_statistics": ([f"{PKG}/evaluation/statistics.py"], ["tests/evaluation"]),
    "evaluation_matching": (
        [f"{PKG}/evaluation/matching.py"],
        ["tests/evaluation", "tests/pipelines/evaluation"],
    ),
    "evaluation_scoring": (
        [f"{PKG}/evaluation/scoring.py"],
        ["tests/evaluation", "tests/pipelines/evaluation"],
    ),
    "stages_protocols": (
        [f"{PKG}/stages.py", f"{PKG}/protocols.py"],
        [
            "tests/test_stages.py",
            "tests/test_known_stages.py",
            "tests/test_protocols.py",
            "tests/test_known_protocols.py",
        ],
    ),
    "mapping_evaluate": (
        [f"{PKG}/mapping/evaluate.py"],
        [
            "tests/mapping/test_map_localization.py",
            "tests/mapping/test_known_evaluate.py",
            "tests/pipelines/map_localization",
            "tests/formats/test_poses_file.py",
        ],
    ),
    "mapping_localize": (
        [f"{PKG}/mapping/localize.py"],
        [
            "tests/mapping/test_map_localization.py",
            "tests/mapping/test_known_parameters.py",
            "tests/mapping/test_query_cameras.py",
            "tests/mapping/test_known_localize.py",
            "tests/pipelines/map_localization",
        ],
    ),
    "mapping_geometry": (
        [f"{PKG}/mapping/matching.py", f"{PKG}/mapping/pairs.py"],
        [
            "tests/mapping/test_map_geometry.py",
            "tests/mapping/test_known_parameters.py",
            "tests/mapping/test_map_cameras.py",
            "tests/mapping/test_known_map_geometry.py",
            "tests/mapping/test_features_learned.py",
            "tests/test_known_cameras_and_headings.py",
        ],
    ),
    "mapping_queries": (
        [f"{PKG}/mapping/queries.py"],
        [
            "tests/mapping/test_queries.py",
            "tests/mapping/test_known_queries.py",
            "tests/mapping/test_query_cameras.py",
            "tests/mapping/test_map_cameras.py",
            "tests/mapping/test_map_localization.py",
            "tests/pipelines/map_localization",
        ],
    ),
    "mapping_map": (
        [f"{PKG}/mapping/sfm_map.py", f"{PKG}/mapping/triangulation.py"],
        [
            "tests/mapping/test_map_geometry.py",
            "tests/mapping/test_known_parameters.py",
            "tests/mapping/test_map_cameras.py",
            "tests/mapping/test_features_maps.py",
            "tests/test_known_cameras_and_headings.py",
            "tests/formats/test_poses_file.py",
            "tests/formats/test_hloc_files_of_a_map.py",
            "tests/datasets/test_sfm_map_dataset.py",
            "tests/pipelines/mapping/test_nodes.py",
            "tests/mapping/test_known_map.py",
        ],
    ),
    "mapping_features": (
        [f"{PKG}/mapping/features.py", f"{PKG}/mapping/learned.py"],
        [
            "tests/mapping/test_features_learned.py",
            "tests/mapping/test_features_maps.py",
            "tests/mapping/test_known_parameters.py",
            "tests/mapping/test_known_localize.py",
            "tests/formats/test_hloc_h5.py",
            "tests/pairing/test_pairing_verify_features.py",
            "tests/evaluation/test_known_matching.py",
            "tests/mapping/test_known_features.py",
        ],
    ),
    "mapping_sfm_from_images": (
        [f"{PKG}/mapping/sfm_from_images.py"],
        ["tests/mapping/test_sfm_from_images.py", "tests/pipelines/mapping/test_sfm_node.py"],
    ),
}

# tests a place's runs leave out, with the reason: mutmut runs every test that covers a mutant's
# function for each survivor, so one slow test multiplies a run's cost
DESELECTED: dict[str, dict[str, str]] = {
    "mapping_sfm_from_images": {
        "tests/mapping/test_sfm_from_images.py::test_the_aachen_sample_shop_front_and_its_night_frame": (
            "the real Aachen photos with ALIKED + LightGlue: 30 s alone (68 s beside a second worker) "
            "for each survivor of the functions it covers; the synthetic command-line tests cover "
            "the same code, and a mutant only it would kill shows here as a survivor"
        )
    }
}

# the block of pyproject.toml this script rewrites in the exported copy
_BLOCK = re.compile(r"^\[tool\.mutmut\]\n(?:(?!^\[).*\n?)*", re.M)


def export_tree(dest: Path) -> str:
    """The committed tree at HEAD into ``dest``; returns the commit."""
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.strip()
    archive = subprocess.run(["git", "archive", "HEAD"], cwd=ROOT, capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return commit


def mutmut_block(files: list[str], tests: list[str], deselected: Iterable[str] = ()) -> str:
    as_list = lambda xs: "[" + ", ".join(json.dumps(x) for x in xs) + "]"  # noqa: E731
    pytest_args = ["-p", "no:randomly", "-q", "-x", "-p", "no:cacheprovider"]
    pytest_args += [a for test in deselected for a in ("--deselect", test)]
    return (
        "[tool.mutmut]\n"
        f'source_paths = ["{PKG}"]\n'
        f"only_mutate = {as_list(files)}\n"
        f'also_copy = ["conf", "README.md", "docs/results"]\n'
        f"pytest_add_cli_args_test_selection = {as_list(tests)}\n"
        f"pytest_add_cli_args = {as_list(pytest_args)}\n"
    )


def _mutmut(cwd: Path, *args: str, timeout: float | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONHASHSEED": "0", "KEDRO_DISABLE_TELEMETRY": "true"}
    return subprocess.run(
        [sys.executable, "-m", "mutmut", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def run_place(
    name: str,
    workers: int,
    max_minutes: float,
    previous: dict,
    rerun: tuple[str, ...] | None = None,
) -> dict:
    """One place's run. ``rerun`` (not ``None``): rerun only the last report's survivors (after adding the
    tests that pin them); the mutants killed last time count as killed (same commit's source)."""
    files, tests = PLACES[name]
    # a rerun checks the last survivors and the mutants the last run did not reach (cut by time)
    names = (
        [s["mutant"] for s in previous.get("survivors", [])] + previous.get("not_checked", [])
        if rerun is not None
        else []
    )
    changed = rerun or ()
    if changed:  # functions edited since the last run: all their mutants again (their names moved)
        names = [n for n in names if not any(fnmatch.fnmatch(n, g) for g in changed)] + list(changed)
    previous_status = dict.fromkeys(previous.get("timeouts", []), "timeout")
    with tempfile.TemporaryDirectory(prefix=f"mutmut_{name}_") as tmp:
        work = Path(tmp)
        commit = export_tree(work)
        # the real-data tests read ../shared beside the project; mutmut runs them from work/mutants
        shared = ROOT.parent / "shared"
        if shared.is_dir():
            (work / "shared").symlink_to(shared, target_is_directory=True)
        pyproject = work / "pyproject.toml"
        text = pyproject.read_text()
        block = mutmut_block(files, tests, DESELECTED.get(name, {}))
        pyproject.write_text(_BLOCK.sub(block, text) if _BLOCK.search(text) else text + "\n" + block)
        started = time.perf_counter()
        try:
            run = _mutmut(work, "run", "--max-children", str(workers), *names, timeout=max_minutes * 60)
            finished = True
        except subprocess.TimeoutExpired as exc:
            run, finished = exc, False
        wall = time.perf_counter() - started
        listed = _mutmut(work, "results", "--all", "true").stdout
        status = dict(re.findall(r"^\s+(\S+): (.+)$", listed, re.M))
        # last survivors a run cut by time did not reach: they stay survivors, named as not rerun
        not_reached = (
            sorted(
                s["mutant"] for s in previous.get("survivors", []) if status.get(s["mutant"]) == "not checked"
            )
            if names
            else []
        )
        if names:  # the others were killed in the last full run; a survivor not reached stays one
            last = {s["mutant"]: s["status"] for s in previous.get("survivors", [])}
            last.update(dict.fromkeys(previous.get("not_checked", []), "not checked"))
            status = {
                m: (last.get(m, s) if s == "not checked" else s)
                if any(fnmatch.fnmatch(m, n) for n in names)
                else previous_status.get(m, "killed")
                for m, s in status.items()
            }
        counts: dict[str, int] = {}
        for s in status.values():
            counts[s] = counts.get(s, 0) + 1
        old = {s["mutant"]: s for s in previous.get("survivors", [])}
        survivors = []
        for mutant, s in sorted(status.items()):
            if s not in ("survived", "no tests"):
                continue
            diff = _mutmut(work, "show", mutant).stdout.split("\n", 1)[-1].strip()
            keep = old.get(mutant, {})
            why = keep.get("why", "") if keep.get("diff") == diff else ""
            survivors.append({"mutant": mutant, "status": s, "diff": diff, "why": why})
        tail = (run.stdout or "")[-2000:] if finished else str(run.stdout or "")[-2000:]
        if not status:
            print(tail, (run.stderr or "")[-4000:] if finished else "", file=sys.stderr)
    return {
        "commit": commit,
        "files": files,
        "tests": tests,
        "deselected": DESELECTED.get(name, {}),
        "workers": workers,
        "wall_s": round(wall, 1),
        "rerun_of_survivors_only": bool(names),
        "full_run_wall_s": previous.get("full_run_wall_s", previous.get("wall_s"))
        if names
        else round(wall, 1),
        "finished": finished,
        "mutants": len(status),
        "by_status": dict(sorted(counts.items())),
        "not_checked": sorted(m for m, s in status.items() if s == "not checked"),
        "timeouts": sorted(m for m, s in status.items() if s == "timeout"),
        "survivors_not_rerun": not_reached,
        "survivors": survivors,
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("places", nargs="*", help=f"of {list(PLACES)} (default: all)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--max-minutes", type=float, default=20.0, help="stop a place's run after this long")
    ap.add_argument("--only-survivors", action="store_true", help="rerun only the last report's survivors")
    ap.add_argument(
        "--changed",
        nargs="*",
        default=[],
        help="with --only-survivors: mutant name patterns of functions edited since (all rerun)",
    )
    ap.add_argument(
        "--out", type=Path, default=RESULTS, help="the report to update (default: the committed one)"
    )
    args = ap.parse_args(argv)
    args.places = args.places or list(PLACES)
    unknown = [p for p in args.places if p not in PLACES]
    if unknown:
        ap.error(f"unknown place(s) {unknown}; known: {list(PLACES)}")
    if shutil.which("git") is None:
        raise SystemExit("mutation_testing: needs git (the committed tree is what is tested)")
    out = args.out
    report = json.loads(out.read_text()) if out.is_file() else {"places": {}}
    report["about"] = (
        "mutmut 3.10 survivors per place (benchmarks/mutation_testing.py); each survivor either "
        "changes no committed figure (its 'why') or is pinned by a known-answer test and gone"
    )
    for name in args.places:
        print(f"mutation testing: {name} ...", flush=True)
        last = report["places"].get(name, {})
        report["places"][name] = run_place(
            name, args.workers, args.max_minutes, last, tuple(args.changed) if args.only_survivors else None
        )
        r = report["places"][name]
        print(f"  {r['mutants']} mutants in {r['wall_s']} s: {r['by_status']}", flush=True)
        # read again before writing: another place's run may have finished meanwhile
        latest = json.loads(out.read_text()) if out.is_file() else {"places": {}}
        latest["about"], latest.setdefault("places", {})[name] = report["about"], r
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(latest, indent=1, ensure_ascii=False) + "\n")
        tmp.replace(out)


if __name__ == "__main__":
    main()
