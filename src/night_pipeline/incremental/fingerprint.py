"""Cheap fingerprints of files and folders, and stable fingerprints of parameter values.

A file's fingerprint is the SHA-256 of its content. Hashing every file on every run would be
slow, so a :class:`FileStatCache` remembers ``(size, mtime_ns, sha256)`` per path: while the
size and modification time are those recorded, the recorded hash is trusted; when either
changed the file is hashed again (so touching a file without changing it does not count as a
change). A folder's fingerprint combines the relative paths and fingerprints of every file
below it.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import pickle
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

_CHUNK = 1 << 20


def sha256_file(path: str | os.PathLike) -> str:
    """SHA-256 of a file's bytes, read in 1 MiB chunks."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def combine(parts: Iterable[Any]) -> str:
    """One SHA-256 over an ordered sequence of strings (or reprs)."""
    digest = hashlib.sha256()
    for part in parts:
        digest.update(str(part).encode("utf-8", "surrogatepass"))
        digest.update(b"\x00")
    return digest.hexdigest()


class FileStatCache:
    """``path -> (size, mtime_ns, sha256)`` so unchanged files are not hashed again.

    ``entries`` is a plain dict (JSON-serialisable) the manifest stores. ``hashed`` counts the
    files whose content had to be read during this process (tests use it).
    """

    def __init__(self, entries: dict[str, list] | None = None):
        self.entries: dict[str, list] = dict(entries or {})
        self.hashed = 0

    def file(self, path: str | os.PathLike) -> str | None:
        """Fingerprint of one file, or ``None`` when it does not exist."""
        key = os.path.abspath(path)
        try:
            st = os.stat(key)
        except FileNotFoundError:
            return None
        cached = self.entries.get(key)
        if cached is not None and cached[0] == st.st_size and cached[1] == st.st_mtime_ns:
            return cached[2]
        digest = sha256_file(key)
        self.hashed += 1
        self.entries[key] = [st.st_size, st.st_mtime_ns, digest]
        return digest

    def files(self, paths: Iterable[str | os.PathLike], root: str | os.PathLike | None = None) -> str | None:
        """Fingerprint of a set of files (named relative to ``root`` where given).

        ``None`` when the set is empty or any file is missing.
        """
        parts = []
        prefix = os.path.join(os.path.abspath(root), "") if root is not None else ""
        for p in sorted(str(x) for x in paths):
            fp = self.file(p)
            if fp is None:
                return None
            if root is None:
                name = p
            elif os.path.isabs(p) and p.startswith(prefix):  # the common case, without relpath's cost
                name = p[len(prefix):]
            else:
                name = os.path.relpath(p, root)
            parts.append(f"{name}={fp}")
        return combine(parts) if parts else None

    def prune(self) -> None:
        """Forget cached paths that no longer exist (keeps the manifest small)."""
        for key in [k for k in self.entries if not os.path.exists(k)]:
            del self.entries[key]


def path_fingerprint(path: str | os.PathLike, cache: FileStatCache) -> str | None:
    """Fingerprint of a file, or of every file below a folder; ``None`` when absent or empty."""
    p = Path(path)
    if p.is_file():
        return cache.file(p)
    if p.is_dir():
        files = [os.path.join(d, f) for d, _, names in os.walk(p) for f in names]
        return cache.files(files, root=p)
    return None


def _canonical(value: Any) -> Any:
    """A JSON-friendly canonical form: dict keys sorted, floats exact, numpy scalars unwrapped."""
    if isinstance(value, Mapping):
        return {str(k): _canonical(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, list | tuple):
        return [_canonical(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, int | str):
        return value
    if isinstance(value, float):
        return repr(value) if (math.isnan(value) or math.isinf(value)) else float.hex(value)
    if hasattr(value, "item") and getattr(value, "shape", None) == ():
        return _canonical(value.item())
    if hasattr(value, "tolist"):
        return {"__array__": _canonical(value.tolist()), "dtype": str(getattr(value, "dtype", ""))}
    raise TypeError(type(value).__name__)


def value_fingerprint(value: Any) -> str:
    """A stable fingerprint of a parameter value (nested dicts, lists, numbers, strings, arrays).

    Dict key order does not matter; ``1`` and ``1.0`` differ (they may behave differently).
    Values JSON cannot express fall back to their pickle.
    """
    try:
        text = json.dumps(_canonical(value), sort_keys=True, separators=(",", ":"))
    except (TypeError, ValueError):
        return hashlib.sha256(pickle.dumps(value, protocol=4)).hexdigest()
    return hashlib.sha256(text.encode()).hexdigest()
