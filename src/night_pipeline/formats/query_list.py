"""The benchmarks' image lists with intrinsics (Aachen Day-Night's
``*_time_queries_with_intrinsics.txt`` and ``database_intrinsics.txt``, RobotCar Seasons' and CMU
Seasons' query lists), as hloc's ``parse_image_list(..., with_intrinsics=True)`` reads them::

    <name> <MODEL> <width> <height> <params...>
    query/night/nexus5x/IMG_1.jpg SIMPLE_RADIAL 1600 1200 1469.2 800 600 -0.0353

any COLMAP camera model with its parameters in COLMAP's order and pixel convention. Read into
image name → camera entry (see :mod:`night_pipeline.formats`), in the file's order.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from night_pipeline.atomic import write_bytes
from night_pipeline.formats.colmap_model import entry_params, parameter_names


def read_query_list(path: str | os.PathLike) -> dict[str, dict]:
    """Image name → camera entry. Blank lines and ``#`` comments are skipped; an unknown model,
    a wrong number of parameters, a size that is not a positive integer, a parameter that is not
    a finite number or a name given twice raises ``ValueError`` naming the file and line."""
    queries: dict[str, dict] = {}
    lines: dict[str, int] = {}
    for lineno, line in enumerate(Path(path).read_text().splitlines(), start=1):
        fields = line.split()
        if not fields or fields[0].startswith("#"):
            continue
        where = f"{path}:{lineno}"
        if len(fields) < 4:
            raise ValueError(f"{where}: expected 'name MODEL width height params...', got {line.strip()!r}")
        name, model, width, height, *params = fields
        try:
            names = parameter_names(model)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        if len(params) != len(names):
            raise ValueError(
                f"{where}: {model.upper()} takes {len(names)} parameters ({', '.join(names)}), "
                f"got {len(params)}"
            )
        if not (width.isdigit() and height.isdigit() and int(width) > 0 and int(height) > 0):
            raise ValueError(f"{where}: width and height must be positive integers, got {width} {height}")
        try:
            values = [float(p) for p in params]
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        if not np.isfinite(values).all():
            raise ValueError(f"{where}: parameters must be finite, got {params}")
        if name in queries:
            raise ValueError(f"{where}: {name!r} already given on line {lines[name]}")
        lines[name] = lineno
        queries[name] = {
            "model": model.upper(),
            "width": int(width),
            "height": int(height),
            **dict(zip(names, values, strict=True)),
        }
    return queries


def write_query_list(path: str | os.PathLike, queries: Mapping[str, Mapping]) -> None:
    """Write image name → camera entry as an intrinsics list (in the mapping's order)."""
    lines = []
    for name, entry in queries.items():
        if not name or any(c.isspace() for c in name):
            raise ValueError(f"query list {path}: the image name {name!r} is empty or holds whitespace")
        params = entry_params(entry, where=f"query list {path}: {name}")
        model = str(entry.get("model", "PINHOLE")).upper()
        lines.append(
            " ".join(
                [name, model, str(int(entry["width"])), str(int(entry["height"])), *(repr(p) for p in params)]
            )
        )
    write_bytes(Path(path), "".join(f"{line}\n" for line in lines).encode())
