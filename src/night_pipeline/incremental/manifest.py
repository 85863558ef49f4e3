"""The manifest of an incremental run: what each node was made from, kept beside the data.

One JSON file (by default ``<data_root>/.incremental/manifest.json``)::

    {"version": 1,
     "nodes": {node_name: {"key": ..., "code": ..., "inputs": {name: fp}, "outputs": {name: fp},
                           "finished": iso-time}},
     "files": {abs_path: [size, mtime_ns, sha256]},
     "code": {"stamp": source stamp, "fingerprints": {node: [callable identity, code fp]}},
     "left_out_outputs": {dataset: the node left out that would make it}}

A node's record is removed (and the file rewritten) before the node starts and written again
only after all of its outputs were saved, each time atomically (temporary file, then rename).
A crash at any moment therefore leaves either the old file or the new one, and never a record
that claims outputs which were only half written.
"""

from __future__ import annotations

import json
import os
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from night_pipeline.atomic import AtomicFile
from night_pipeline.incremental.fingerprint import FileStatCache

VERSION = 1


class Manifest:
    """Records per node, plus the file stat cache, in one JSON file written atomically."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.nodes: dict[str, dict[str, Any]] = {}
        files: dict[str, list] = {}
        self.code: dict[str, Any] = {}  # the code fingerprints of the last plan, under its source stamp
        self.left_out_outputs: dict[str, str] = {}  # what a cut pipeline must read as absent
        self.unfinished_outputs: dict[str, str] = {}  # what a cut pipeline must not read at all
        if self.path.is_file():
            try:
                data = json.loads(self.path.read_text())
            except (OSError, json.JSONDecodeError):
                data = {}  # an unreadable manifest only means a full run
            if data.get("version") == VERSION:
                self.nodes = data.get("nodes", {})
                files = data.get("files", {})
                self.code = data.get("code", {})
                self.left_out_outputs = data.get("left_out_outputs", {})
                self.unfinished_outputs = data.get("unfinished_outputs", {})
        self.cache = FileStatCache(files)

    def get(self, node: str) -> dict[str, Any] | None:
        return self.nodes.get(node)

    def start(self, node: str, outputs: list[str]) -> None:
        """Forget a node before it runs and mark its outputs unfinished until :meth:`record`
        (persisted at once)."""
        self.nodes.pop(node, None)
        self.unfinished_outputs.update(dict.fromkeys(outputs, node))
        self.save()

    def planned(self, outputs: dict[str, str]) -> None:
        """Mark the outputs (dataset -> node) of the nodes a run is about to remake unfinished
        until each node is recorded: a run that fails or is stopped before reaching them leaves
        them marked, their files being made from what the inputs were before (persisted at once)."""
        self.unfinished_outputs.update(outputs)
        self.save()

    def settled(self, node: str) -> None:
        """``node``'s outputs are current after all (it is up to date, or left out): unmarked."""
        self.unfinished_outputs = {d: n for d, n in self.unfinished_outputs.items() if n != node}

    def record(self, node: str, record: dict[str, Any]) -> None:
        """Store a node's record after its outputs were saved (persisted at once)."""
        self.nodes[node] = {**record, "finished": datetime.now(UTC).isoformat(timespec="seconds")}
        self.settled(node)
        self.save()

    def save(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        payload = {"version": VERSION, "nodes": self.nodes, "files": self.cache.entries, "code": self.code,
                   "left_out_outputs": self.left_out_outputs, "unfinished_outputs": self.unfinished_outputs}
        # temporary name, fsync, rename; a failed write (a full disk) names the manifest's path
        with AtomicFile(self.path, "w", fsync=True, prefix=".manifest-") as fh:
            json.dump(payload, fh, separators=(",", ":"))
