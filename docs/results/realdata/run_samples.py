"""Both real samples through the README's own-data path; their tables into this folder.

    python docs/results/realdata/run_samples.py [--work /tmp/realdata]

For each sample of ``../shared/realdata`` (RobotCar: ``db*`` day, ``query*`` night; Aachen:
``ref*`` day, ``query`` night), a copy of this project with ``raw_root`` pointing at the sample
laid out in the raw layout (frames, metadata without GPS or poses, ``cameras.json``), then
``kedro run --pipelines from_ingestion``; the Aachen sample, with one night frame, puts every
frame in the test split. Writes ``<sample>_frame_pairs.csv``, ``<sample>_stage_plan.json`` and,
where frames could be scored, ``<sample>_frame_matching_table.csv``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[3]
OUT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))
from tests.support import REALDATA, sample_layout  # noqa: E402  (the test suite's layout, reused)

SAMPLES = {
    "robotcar": ("robotcar_sample", "db", ""),
    "aachen": (
        "aachen_sample",
        "ref",
        "annotation:\n  split:\n    fractions: {train: 0.0, val: 0.0, test: 1.0}\n",
    ),
}


def run_sample(name: str, work: Path) -> None:
    folder, day_prefix, local_parameters = SAMPLES[name]
    project, raw = work / name / "project", work / name / "my_drive"
    shutil.rmtree(work / name, ignore_errors=True)
    (project / "conf").mkdir(parents=True)
    shutil.copy(ROOT / "pyproject.toml", project)
    shutil.copytree(ROOT / "conf" / "base", project / "conf" / "base")
    (project / "conf" / "local").mkdir()
    (project / "src").mkdir()
    sample_layout(raw, REALDATA / folder, day_prefix)
    (project / "conf" / "local" / "globals.yml").write_text(f"raw_root: {raw}\n")
    if local_parameters:
        (project / "conf" / "local" / "parameters.yml").write_text(local_parameters)
    env = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true"}
    subprocess.run(
        [sys.executable, "-m", "kedro", "run", "--pipelines", "from_ingestion"],
        cwd=project,
        env=env,
        check=True,
    )
    data = project / "data"
    pairs = pd.read_parquet(data / "03_primary" / "frame_pairs.parquet")
    pairs.drop(columns=["homography"]).to_csv(OUT / f"{name}_frame_pairs.csv", index=False)
    shutil.copy(data / "08_reporting" / "stage_plan.json", OUT / f"{name}_stage_plan.json")
    table = data / "08_reporting" / "frame_matching_table.csv"
    if table.exists():
        pd.read_csv(table).round(3).to_csv(OUT / f"{name}_frame_matching_table.csv", index=False)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--work", type=Path, default=Path("/tmp/realdata"))
    args = ap.parse_args()
    for name in SAMPLES:
        run_sample(name, args.work)


if __name__ == "__main__":
    main()
