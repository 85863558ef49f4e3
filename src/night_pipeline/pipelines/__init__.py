"""The project's pipelines: one package per stage, and two composites built from the stages.

The composites (``from_ingestion``, ``paper``) are packages of their own, so that Kedro's
selective loading (``kedro run --pipelines from_ingestion`` imports only the module named) finds
them; they assemble the stages through :func:`stage_pipelines`, never through the registry.
"""

from __future__ import annotations

import importlib
import pkgutil

COMPOSITES = ("from_ingestion", "paper")


def stage_names() -> list[str]:
    """Every stage package under ``night_pipeline.pipelines`` (not the composites), sorted."""
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if m.ispkg and m.name not in COMPOSITES)


def stage_pipelines(exclude: tuple[str, ...] = ()):
    """``{stage: its create_pipeline()}`` for every stage not in ``exclude``."""
    return {
        name: importlib.import_module(f"{__name__}.{name}").create_pipeline()
        for name in stage_names()
        if name not in exclude
    }
