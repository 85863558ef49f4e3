"""The known-map training curve of the proposed patch pix2pix: one recipe per call, fitted on the
known_map protocol's training patches and scored on its test patches exactly as the pipeline does
(the same public functions: ``translation.fitting`` and ``evaluation.scoring``), beside CLAHE and
the night input; one JSON line per recipe, appended to ``--out``.

Usage (from the repository root, after a conf/quality run up to the control-day pairing — with
ground-truth instances, as conf/quality's known map has, the detector need not have run; the
known map's patches are cut here by the domain functions the patches pipeline calls)::

    python docs/results/quality/known_map_curve.py --set ngf=32 n_epochs=12 n_epochs_decay=12 \\
        [--project .] [--env quality] [--out docs/results/quality/known_map_curve.jsonl]

Each recipe checkpoints under ``06_models/translation/known_map_curve/<recipe>`` (a rerun
resumes it). The counts, intervals (resampled by sign) and the paired difference with CLAHE are
those of the matching table.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import yaml
from kedro.framework.session import KedroSession
from kedro.framework.startup import bootstrap_project

from night_pipeline import protocols
from night_pipeline.evaluation import scoring
from night_pipeline.translation import fitting

COMPARED = ("night_input", "clahe", "patch_pix2pix")


def _recipe(items: list[str]) -> dict:
    return {k: yaml.safe_load(v) for k, _, v in (item.partition("=") for item in items)}


FRAME_DATA = ("frame_index", "data_split", "annotations", "frame_pairs", "control_frame_pairs")


def known_map_patches(protocol: protocols.Protocol, frames: dict, params: dict) -> tuple:
    """The known map's patch pairs and control-day pairs from the run's frame-level artefacts, by the
    domain functions the patches pipeline's nodes call (the script needs no run of those nodes)."""
    from night_pipeline.patches import extract
    from night_pipeline.segmentation.steps import ground_truth_instances

    frames["split"] = protocols.protocol_split(protocol, frames["frame_index"], frames["data_split"])
    by_truth = protocol.instances == "ground_truth"
    instances = ground_truth_instances(frames["annotations"]) if by_truth else frames["instances"]
    objects = extract.collect_semantic_objects(
        frames["frame_index"], frames["annotations"], instances, frames["split"], params
    )
    by_place = protocol.split == "by_place"
    pairs, index, report = extract.extract_patch_pairs(
        objects, frames["frame_index"], frames["frame_pairs"], params, one_split_per_object=by_place
    )
    pairs, index, _ = protocols.thin_patch_set(pairs, index, report, protocol)
    tested = objects[objects["frame_id"].isin(set(index.loc[index["split"] == "test", "night_frame_id"]))]
    control_pairs, control_index, _ = extract.extract_patch_pairs(
        tested, frames["frame_index"], frames["control_frame_pairs"], params, one_split_per_object=by_place
    )
    return index, pairs, protocols.same_test_patches(control_pairs, control_index, index)


def _target(converted: dict, pairs: dict, patches, evaluation: dict) -> dict:
    """The compared methods' verified counts against one day target, and proposed minus CLAHE."""
    table, _, verdict = scoring.summarise_patch_scores(
        scoring.score_patches(converted, pairs, patches, evaluation), evaluation
    )
    rows = table.set_index("method").loc[list(COMPARED)]
    counts = ("aligned_matches", "aligned_matches_ci_low", "aligned_matches_ci_high")
    paired = (
        "proposed_minus_this_mean_difference",
        "proposed_minus_this_ci_low",
        "proposed_minus_this_ci_high",
    )
    return {
        "test_pairs": int(rows["patches"].iloc[0]),
        "test_signs": int(rows["signs"].iloc[0]),
        **{m: [round(float(rows.loc[m, c]), 2) for c in counts] for m in COMPARED},
        "proposed_minus_clahe": [round(float(rows.loc["clahe", c]), 2) for c in paired],
        "proposed_beats_every_other_method": verdict["proposed_beats_every_other_method"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", nargs="*", default=[], help="patch_pix2pix parameters, key=value")
    parser.add_argument("--project", type=Path, default=Path.cwd())
    parser.add_argument("--env", default="quality")
    parser.add_argument("--out", type=Path, default=Path("docs/results/quality/known_map_curve.jsonl"))
    args = parser.parse_args()
    recipe = _recipe(args.set)
    out = args.out.resolve()
    project = args.project.resolve()
    bootstrap_project(project)
    os.chdir(project)  # catalog paths are relative to the project root
    with KedroSession.create(project_path=project, env=args.env) as session:
        catalog = session.load_context().catalog
        protocol = protocols.Protocol.from_params(catalog.load("params:protocols.known_map"))
        translation = protocols.translation_settings(catalog.load("params:translation"), protocol)
        evaluation = catalog.load("params:evaluation")
        frames = {name: catalog.load(name) for name in FRAME_DATA}
        if protocol.instances != "ground_truth":  # the detector's instances only where they are cut around
            frames["instances"] = catalog.load("instances")
        params = catalog.load("params:patches")
    patches, pairs, control = known_map_patches(protocol, frames, params)
    data = fitting.TranslationData(
        patches, pairs, frames["frame_pairs"], frames["frame_index"], frames["split"]
    )
    name = "_".join(f"{k}{v}" for k, v in sorted(recipe.items())) or "default"
    translation["enabled"] = ["patch_pix2pix", "clahe"]
    translation["methods"]["patch_pix2pix"].update(recipe)
    translation["checkpoint_dir"] = str(Path(translation["checkpoint_dir"]).parent / "known_map_curve" / name)
    translation["data"]["max_test_frames"] = 0  # patches only: no whole frame is converted beyond theirs

    start = time.perf_counter()
    translators, _ = fitting.fit_translators(data, translation)
    fit_s = time.perf_counter() - start
    converted, _ = fitting.convert_test_set(translators, data, translation)
    result = {
        "recipe": recipe,
        "train_pairs": int((patches["split"] == "train").sum()),
        "fit_s": round(fit_s),
        "map_day": _target(converted, pairs, patches, evaluation),
        "control_day": _target(converted, *control, evaluation),
    }
    line = json.dumps(result)
    print(line)
    with out.open("a") as f:
        f.write(line + "\n")


if __name__ == "__main__":
    main()
