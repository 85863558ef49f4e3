"""What atomic saves cost: each kind of dataset the catalog saves, written plain (in place, as
Kedro's datasets write) and atomically (temporary name, then rename: what ``RunGuardHooks``
makes of every save), alternating in the same run, on the same disk.

Kinds, at the sizes of conf/test's outputs: a parquet table (``frame_index``, 2,000 rows), a JSON
report (``ingestion_report``), a CSV table (``matching_table``), a pickled object of 2 MB, and a
partitioned folder of 40 PNG masks with ``overwrite: true`` (atomic: filled beside and swapped
in). Per kind, ``--rounds`` rounds of plain then atomic (the order flipped every round), each
round ``--saves`` saves; the median time of a save and the ratio atomic / plain. Writes
``benchmarks/results/atomic_saves.json``.

    python benchmarks/atomic_saves.py [--rounds 15] [--saves 10] [--dir data]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from fsspec.implementations.local import LocalFileSystem
from kedro.io import DataCatalog

from night_pipeline.datasets.atomic_saves import make_saves_atomic

ROOT = Path(__file__).resolve().parents[1]
RESULT = ROOT / "benchmarks" / "results" / "atomic_saves.json"


def _values() -> dict:
    rng = np.random.default_rng(0)
    return {
        "parquet_table": pd.DataFrame(
            {
                "frame_id": [f"day_1/{i:06d}" for i in range(2000)],
                "x": rng.normal(size=2000),
                "y": rng.normal(size=2000),
                "heading": rng.uniform(0, 360, 2000),
            }
        ),  # fmt: skip
        "json_report": {
            "frames": 2000,
            "bad": [],
            "traversals": {f"t{i}": {"frames": 500} for i in range(4)},
        },
        "csv_table": pd.DataFrame({"method": [f"m{i}" for i in range(40)], "share": rng.uniform(size=40)}),
        "pickle_2mb": {"points": rng.normal(size=(250_000,))},
        "png_masks_x40": {
            f"f{i:03d}": rng.integers(0, 2, (120, 160), dtype=np.uint8) * 255 for i in range(40)
        },
    }


def _config(folder: Path) -> dict:
    return {
        "parquet_table": {"type": "pandas.ParquetDataset", "filepath": str(folder / "frame_index.parquet")},
        "json_report": {"type": "json.JSONDataset", "filepath": str(folder / "ingestion_report.json")},
        "csv_table": {"type": "pandas.CSVDataset", "filepath": str(folder / "matching_table.csv"),
                      "save_args": {"index": False}},
        "pickle_2mb": {"type": "pickle.PickleDataset", "filepath": str(folder / "world.pkl")},
        "png_masks_x40": {"type": "partitions.PartitionedDataset", "path": str(folder / "masks"),
                          "dataset": "night_pipeline.datasets.image_dataset.OpenCVImageDataset",
                          "filename_suffix": ".png", "overwrite": True},
    }  # fmt: skip


def _plain(dataset) -> None:
    """Undo what the project does to a dataset: Kedro's own in-place writes."""
    from kedro_datasets.partitions import PartitionedDataset

    if isinstance(dataset, PartitionedDataset):

        class Plain:  # OpenCVImageDataset writes atomically by itself: give it a plain file system
            __name__ = "OpenCVImageDataset"

            def __call__(self, **kwargs):
                from night_pipeline.datasets.image_dataset import OpenCVImageDataset

                ds = OpenCVImageDataset(**kwargs)
                ds._fs = LocalFileSystem(**ds._fs.storage_options)
                return ds

        dataset._dataset_type = Plain()
    else:
        dataset._fs = LocalFileSystem(**dataset._fs.storage_options)


def _time(dataset, value, saves: int) -> float:
    started = time.perf_counter()
    for _ in range(saves):
        dataset.save(value)
    return (time.perf_counter() - started) / saves


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--saves", type=int, default=10)
    parser.add_argument("--dir", default=str(ROOT / "data"), help="a folder on the disk the data lives on")
    args = parser.parse_args()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                          check=True).stdout.strip()  # fmt: skip
    Path(args.dir).mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".bench_atomic_", dir=args.dir))
    try:
        plain = DataCatalog.from_config(_config(work / "plain"))
        atomic = DataCatalog.from_config(_config(work / "atomic"))
        values = _values()
        kinds = {}
        for name, value in values.items():
            p, a = plain.get(name), atomic.get(name)
            _plain(p)
            assert make_saves_atomic(a), name
            p.save(value)  # warm: imports, folders, page cache
            a.save(value)
            times: dict[str, list[float]] = {"plain": [], "atomic": []}
            for r in range(args.rounds):
                order = [("plain", p), ("atomic", a)] if r % 2 == 0 else [("atomic", a), ("plain", p)]
                for label, dataset in order:
                    times[label].append(_time(dataset, value, args.saves))
            med = {k: statistics.median(v) for k, v in times.items()}
            files = [f for f in (work / "atomic").rglob("*") if f.is_file() and _owner(f) == name]
            kinds[name] = {
                "plain_ms": round(med["plain"] * 1e3, 3),
                "atomic_ms": round(med["atomic"] * 1e3, 3),
                "ratio": round(med["atomic"] / med["plain"], 3),
                "overhead_ms": round((med["atomic"] - med["plain"]) * 1e3, 3),
                "bytes": sum(f.stat().st_size for f in files),
                "all_ms": {k: [round(t * 1e3, 3) for t in v] for k, v in times.items()},
            }
            print(f"{name:15s} plain {med['plain'] * 1e3:8.2f} ms  atomic {med['atomic'] * 1e3:8.2f} ms  "
                  f"ratio {med['atomic'] / med['plain']:.3f}")  # fmt: skip
    finally:
        shutil.rmtree(work, ignore_errors=True)
    result = {
        "head": head,
        "cpus": os.cpu_count(),
        "rounds": args.rounds,
        "saves_per_round": args.saves,
        "disk": "the data folder's (" + args.dir + ")",
        "filesystem": " ".join(
            subprocess.run(
                ["df", "-T", args.dir], capture_output=True, text=True, check=False
            ).stdout.split()[-6:-5]
        ),
        "kinds": kinds,
        "ratio_range": [min(k["ratio"] for k in kinds.values()), max(k["ratio"] for k in kinds.values())],
    }
    RESULT.write_text(json.dumps(result, indent=2) + "\n")
    print(f"-> {RESULT}")


OWNERS = {"frame_index": "parquet_table", "ingestion_report": "json_report", "matching_table": "csv_table",
          "world": "pickle_2mb", "masks": "png_masks_x40"}  # fmt: skip


def _owner(path: Path) -> str:
    """The kind a file under the benchmark's folder belongs to."""
    return next((kind for stem, kind in OWNERS.items() if stem in path.parts or path.stem == stem), "")


if __name__ == "__main__":
    main()
