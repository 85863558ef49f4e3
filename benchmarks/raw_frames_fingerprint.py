"""What fingerprinting the raw frames adds to an incremental run (the ``raw_frames`` input).

For each raw folder given: the runner's fingerprint of the ``FrameFolderDataset`` cold (a new
stat cache: every file hashed, the first run after this change) and warm (sizes and
modification times as recorded: what every later no-op run pays), against the baseline in the
same run: listing the folder alone, the least any check that sees added or deleted frames must
do. Also the bytes the stat cache adds to the manifest and the time to serialise it, since
the manifest is rewritten after every node. Median of ``--rounds``.

    python benchmarks/raw_frames_fingerprint.py data/01_raw/synthetic_drive [more roots]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

from night_pipeline.datasets.frame_folder_dataset import FrameFolderDataset
from night_pipeline.incremental.fingerprint import FileStatCache
from night_pipeline.ingestion.sources import list_image_files
from night_pipeline.runners._datasets import files_fingerprint

RESULT = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "raw_frames_fingerprint.json"


def _seconds(fn, rounds: int) -> float:
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def measure(root: Path, rounds: int) -> dict:
    dataset = FrameFolderDataset(path=str(root))
    frames = len(list_image_files(root))
    listing = _seconds(lambda: list_image_files(root), rounds)
    cold = _seconds(lambda: files_fingerprint(dataset, FileStatCache()), rounds)
    cache = FileStatCache()
    first = files_fingerprint(dataset, cache)
    warm = _seconds(lambda: files_fingerprint(dataset, cache), rounds)
    assert files_fingerprint(dataset, cache) == first
    text = json.dumps(cache.entries, separators=(",", ":"))
    dump = _seconds(lambda: json.dumps(cache.entries, separators=(",", ":")), rounds)
    return {"root": str(root), "frames": frames, "bytes": sum(e[0] for e in cache.entries.values()),
            "listing_s": listing, "cold_s": cold, "warm_s": warm, "warm_over_listing": warm / listing,
            "manifest_bytes_added": len(text), "manifest_dump_s": dump}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("roots", nargs="+", type=Path)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    rows = [measure(root, args.rounds) for root in args.roots]
    for r in rows:
        print(f"{r['frames']:>5} frames ({r['bytes'] / 1e6:.0f} MB): listing {r['listing_s'] * 1e3:.1f} ms, "
              f"fingerprint warm {r['warm_s'] * 1e3:.1f} ms ({r['warm_over_listing']:.2f}x listing), "
              f"cold {r['cold_s']:.2f} s; manifest +{r['manifest_bytes_added'] / 1e3:.0f} kB, "
              f"{r['manifest_dump_s'] * 1e3:.1f} ms to serialise")
    RESULT.write_text(json.dumps({"rounds": args.rounds, "results": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
