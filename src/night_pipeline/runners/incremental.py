"""``IncrementalRunner``: run only the nodes whose outputs are missing or out of date.

Kedro hooks cannot skip a node and ``--only-missing-outputs`` only checks that output files
exist, so the decision lives in a runner. For every node, in topological order, the runner
compares what the node would be made from now with what its outputs were made from the last
time it finished (the manifest, see :mod:`night_pipeline.incremental.manifest`):

- the fingerprint of its code (:func:`night_pipeline.incremental.function_fingerprint`);
- the value of every parameter input (``params:<x>``: a change re-runs the nodes that take
  ``params:<x>``, at the granularity of those inputs);
- the fingerprint of every persisted input (files: size and modification time, the content
  hash when those changed; partitioned datasets: every partition);
- for an in-memory input, the fingerprint of the node that produces it (its code and inputs);
- the fingerprint of every persisted output as it was right after saving: a deleted or edited
  output makes its producer run again.

A node whose upstream node runs runs too. Then, walking backwards, a node that is up to date
but produces an in-memory dataset a running node needs is added (in-memory data does not
outlive a run); such a node re-makes the same outputs, so it does not force its other
consumers to run.

Before a node starts its record is removed from the manifest; it is written again, with the
new fingerprints, only after every output is saved. ``force=True`` (``kedro run --full``)
runs everything and records fresh fingerprints.

A node that raises :class:`~night_pipeline.stages.StageSkipped` (its stage needs labels or poses
the data lacks) is *left out*, not failed: the runner logs one line with the reason, records the
decision (a rerun with the same inputs leaves it out again without running it), and leaves out
every node that needs one of its outputs. A node tagged ``reads_absent_inputs`` whose input is an
``OptionalDataset`` made by a left-out node runs and reads that input as absent (never a stale
file of an earlier run).
"""

from __future__ import annotations

import logging
import os
import sys
from collections import Counter
from dataclasses import dataclass, field
from itertools import chain
from pathlib import Path
from typing import TYPE_CHECKING, Any

from kedro.pipeline import Pipeline
from kedro.runner import SequentialRunner
from kedro.runner.task import Task

from night_pipeline.incremental.codehash import callable_identity, function_fingerprint, source_stamp
from night_pipeline.incremental.fingerprint import combine
from night_pipeline.incremental.manifest import Manifest
from night_pipeline.runners._datasets import FILES, MEMORY, PARAMS, UNKNOWN, fingerprint, get_dataset, kind_of
from night_pipeline.stages import READS_ABSENT, StageSkipped

if TYPE_CHECKING:
    from kedro.pipeline.node import Node

MANIFEST_NAME = os.path.join(".incremental", "manifest.json")

logger = logging.getLogger(__name__)


def _dataset_of(name: str) -> str:
    """``x`` for a transcoded ``x@plot`` / ``x@png``: one dataset saved and read two ways."""
    return name.split("@", 1)[0]


def _not_a_left_out_stage(record: logging.LogRecord) -> bool:
    """Kedro's node logs every exception as a failure; a left-out stage is logged by the runner."""
    return not isinstance(sys.exc_info()[1], StageSkipped)


MANIFEST_DATASET = "incremental_manifest"


def manifest_path_of(catalog: Any) -> Path:
    """Where ``catalog`` keeps the manifest: the path of its ``incremental_manifest`` entry
    (``conf/base/catalog.yml``: under the environment's ``data_root``), else ``data/.incremental``."""
    dataset = get_dataset(catalog, MANIFEST_DATASET) if catalog is not None else None
    path = getattr(dataset, "_filepath", None)
    return Path(str(path)) if path is not None else Path("data") / MANIFEST_NAME


@dataclass
class Plan:
    """What an incremental run will do: nodes to run (in order) and why."""

    run: list[Node] = field(default_factory=list)
    skip: list[Node] = field(default_factory=list)
    reasons: dict[str, str] = field(default_factory=dict)
    left_out: dict[str, str] = field(default_factory=dict)  # node -> why its stage cannot run

    @property
    def run_names(self) -> list[str]:
        return [n.name for n in self.run]

    @property
    def skip_names(self) -> list[str]:
        return [n.name for n in self.skip]


class IncrementalRunner(SequentialRunner):
    """A ``SequentialRunner`` that skips nodes whose outputs are up to date.

    Args:
        is_async: load and save with threads, as Kedro's runners.
        force: run every node (and record fresh fingerprints).
        manifest_path: where the fingerprints live (default: ``<data_root>/.incremental/manifest.json``).
        packages: the packages whose source counts as the project's code (default: the Kedro
            project's package).
        source_pipeline: where the producers of a cut pipeline's in-memory inputs are found
            (default: the registered pipeline holding every node of the one run).
    """

    def __init__(
        self,
        is_async: bool = False,
        force: bool = False,
        manifest_path: str | os.PathLike | None = None,
        packages: tuple[str, ...] | list[str] | str | None = None,
        source_pipeline: Pipeline | None = None,
    ):
        super().__init__(is_async=is_async)
        self.force = bool(force) if not isinstance(force, str) else force.lower() in {"1", "true", "yes"}
        self.manifest_path = Path(manifest_path) if manifest_path else None
        if isinstance(packages, str):
            packages = tuple(p for p in packages.split(",") if p)
        self.packages = tuple(packages) if packages else None
        self.source_pipeline = source_pipeline
        self.last_plan: Plan | None = None
        self._manifest: Manifest | None = None
        self._keys: dict[str, str] = {}
        self._producers: dict[str, Node] = {}
        self._code: dict[str, str] = {}
        self._identities: dict[str, str] = {}
        self._known_code: dict[str, list] = {}
        self._stamp = ""
        self._unavailable: dict[str, str] = {}  # dataset -> the left-out node that would make it

    # ---------------------------------------------------------------- fingerprints
    def _packages(self) -> tuple[str, ...]:
        if self.packages:
            return self.packages
        from kedro.framework.project import PACKAGE_NAME

        return (PACKAGE_NAME or "night_pipeline",)

    def _code_fp(self, node: Node) -> str:
        if node.name not in self._code:
            identity = callable_identity(node.func)
            known = self._known_code.get(node.name)
            if known is not None and known[0] == identity:  # no source file changed since it was computed
                self._code[node.name] = known[1]
            else:
                module = getattr(node.func, "__module__", "") or ""
                package = next(
                    (p for p in self._packages() if module == p or module.startswith(p + ".")),
                    self._packages()[0],
                )
                self._code[node.name] = function_fingerprint(node.func, package)
            self._identities[node.name] = identity
        return self._code[node.name]

    def _load_code_fingerprints(self) -> None:
        """The last plan's code fingerprints, if the project's source is as it was then (parsing
        the package for every node is most of a no-op run's planning)."""
        self._stamp = source_stamp(self._packages())
        code = self._manifest.code
        self._known_code = code.get("fingerprints", {}) if code.get("stamp") == self._stamp else {}

    def _save_code_fingerprints(self) -> None:
        known = self._known_code if self._manifest.code.get("stamp") == self._stamp else {}
        fingerprints = {**known, **{n: [self._identities[n], fp] for n, fp in self._code.items()}}
        self._manifest.code = {"stamp": self._stamp, "fingerprints": fingerprints}

    def _inputs_fp(self, node: Node, catalog: Any) -> dict[str, str | None]:
        """Fingerprint of each input as it is now (memory: the producer's key)."""
        cache = self._manifest.cache
        out: dict[str, str | None] = {}
        for name in node.inputs:
            if _dataset_of(name) in self._unavailable:  # made by a left-out node: absent, whatever is on disk
                out[name] = combine(["absent", name])
                continue
            kind, fp = fingerprint(catalog, name, cache)
            if kind == MEMORY:
                producer = self._producers.get(name)
                fp = None if producer is None else "node:" + self._keys.get(producer.name, "?")
            elif kind == UNKNOWN:
                fp = None
            elif fp is None and getattr(get_dataset(catalog, name), "optional", False):
                fp = combine(["absent", name])  # an optional input's absence is a state, not a gap
            out[name] = fp
        return out

    def _outputs_fp(self, node: Node, catalog: Any) -> dict[str, str | None]:
        cache = self._manifest.cache
        out = {}
        for name in node.outputs:
            kind, fp = fingerprint(catalog, name, cache)
            if fp is None and getattr(get_dataset(catalog, name), "optional", False):
                fp = combine(["absent", name])  # saved as nothing (an empty partitioned dataset)
            out[name] = fp if kind in (FILES, UNKNOWN) else MEMORY
        return out

    def _key(self, node: Node, inputs: dict[str, str | None]) -> str:
        return combine(
            [self._code_fp(node), *sorted(node.outputs), *(f"{k}={v}" for k, v in sorted(inputs.items()))]
        )

    # ---------------------------------------------------------------- planning
    def plan(self, pipeline: Pipeline, catalog: Any) -> Plan:
        """Decide which nodes of ``pipeline`` must run, without running anything."""
        if self._manifest is None:
            self._manifest = Manifest(self.manifest_path or manifest_path_of(catalog))
        self._load_code_fingerprints()
        nodes = pipeline.nodes  # topological order
        self._producers = {out: n for n in nodes for out in n.outputs}
        self._keys = {}
        self._unavailable = {}
        plan = Plan()
        dirty: set[str] = set()
        for node in nodes:
            blocked = self._blocked_by(node, catalog)
            if blocked:
                self._leave_out(node, blocked, plan)
                continue
            inputs = self._inputs_fp(node, catalog)
            self._keys[node.name] = self._key(node, inputs)
            record = self._manifest.get(node.name) or {}
            if (
                "left_out" in record
                and not self.force
                and not self._reason(node, inputs, catalog, dirty, check_outputs=False)
            ):
                self._leave_out(node, record["left_out"], plan)  # same inputs: the same decision
                continue
            reason = "full run requested" if self.force else self._reason(node, inputs, catalog, dirty)
            if reason:
                dirty.add(node.name)
                plan.reasons[node.name] = reason
        # in-memory data does not outlive a run: its producer runs when a consumer does
        needed = set(dirty)
        for node in reversed(nodes):
            if node.name not in needed:
                continue
            for name in node.inputs:
                producer = self._producers.get(name)
                if producer is not None and producer.name not in needed and kind_of(catalog, name) == MEMORY:
                    needed.add(producer.name)
                    plan.reasons[producer.name] = f"makes in-memory '{name}' that '{node.name}' needs"
        plan.run = [n for n in nodes if n.name in needed and n.name not in plan.left_out]
        plan.skip = [n for n in nodes if n.name not in needed and n.name not in plan.left_out]
        self.last_plan = plan
        return plan

    def _blocked_by(self, node: Node, catalog: Any) -> str:
        """Why ``node`` cannot run: an input a left-out node would make, unless ``node`` reads it as
        absent (tagged ``reads_absent_inputs`` and the input an ``OptionalDataset``)."""
        reads_absent = READS_ABSENT in node.tags
        for name in node.inputs:
            if _dataset_of(name) in self._unavailable and not (
                reads_absent and getattr(get_dataset(catalog, name), "optional", False)
            ):
                return f"needs '{name}', which left-out '{self._unavailable[_dataset_of(name)]}' makes"
        return ""

    def _leave_out(self, node: Node, reason: str, plan: Plan | None, log: bool = False) -> None:
        """Mark ``node``'s outputs unavailable to the rest of the run (logged once: by the plan,
        or here when the decision is taken while running)."""
        if plan is not None:
            plan.left_out[node.name] = reason
        for name in node.outputs:
            self._unavailable[_dataset_of(name)] = node.name
        if log:
            self._logger.warning("Left out %s: %s", node.name, reason)

    def _reason(  # noqa: PLR0911  (one return per reason)
        self, node: Node, inputs: dict[str, str | None], catalog: Any, dirty: set[str],
        check_outputs: bool = True,
    ) -> str:
        record = self._manifest.get(node.name)
        if record is None:
            return "no record of a finished run"
        if record.get("code") != self._code_fp(node):
            return "its code changed"
        old_inputs = record.get("inputs", {})
        for name, fp in inputs.items():
            producer = self._producers.get(name)
            if producer is not None and producer.name in dirty:
                return f"upstream node '{producer.name}' runs"
            if fp is None:
                kind = kind_of(catalog, name)
                if kind == MEMORY:
                    return f"in-memory input '{name}' is made outside this run"
                if kind == UNKNOWN:
                    return f"input '{name}' cannot be fingerprinted"
                return f"input '{name}' is missing"
            if old_inputs.get(name) != fp:
                kind = kind_of(catalog, name)
                what = "parameter" if kind == PARAMS else "input"
                return f"{what} '{name}' changed"
        if set(old_inputs) != set(inputs):
            return "its inputs changed"
        if not check_outputs:
            return ""
        old_outputs = record.get("outputs", {})
        for name, fp in self._outputs_fp(node, catalog).items():
            if fp is None:
                return f"output '{name}' is missing"
            if old_outputs.get(name) != fp:
                return f"output '{name}' changed since it was made"
        return ""

    def _with_memory_producers(self, pipeline: Pipeline, catalog: Any) -> Pipeline:
        """``pipeline`` with the nodes that make its free in-memory inputs, taken from the
        registered pipeline it was cut from (``--from-nodes X`` where X reads in-memory data):
        in-memory data does not outlive a run, so without them X could not even be planned.
        The planner then runs those producers only if X runs."""
        free = {d for d in pipeline.inputs() if kind_of(catalog, d) == MEMORY}
        if not free:
            return pipeline
        source = self.source_pipeline
        if source is None:
            try:
                from kedro.framework.project import pipelines

                names = {n.name for n in pipeline.nodes}
                source = next((p for key in ("__default__", *sorted(pipelines)) if (p := pipelines.get(key))
                               and names <= {n.name for n in p.nodes}), None)
            except Exception:  # noqa: BLE001  (no project configured: nothing to complete from)
                source = None
        made = free & set(source.all_outputs()) if source is not None else set()
        return pipeline + source.to_outputs(*made) if made else pipeline

    # ---------------------------------------------------------------- running
    def run(
        self,
        pipeline: Pipeline,
        catalog: Any,
        hook_manager: Any = None,
        run_id: str | None = None,
        only_missing_outputs: bool = False,
    ) -> dict[str, Any]:
        del only_missing_outputs  # subsumed: a missing output always makes its node run
        self._manifest = Manifest(self.manifest_path or manifest_path_of(catalog))
        pipeline = self._with_memory_producers(pipeline, catalog)
        for ds in pipeline.datasets():  # materialise factory patterns before fingerprinting
            catalog.get(ds, fallback_to_runtime_pattern=True)
        plan = self.plan(pipeline, catalog)
        total = len(pipeline.nodes)
        if plan.skip:
            self._logger.info(
                "Incremental run: %d of %d nodes up to date, skipped: %s",
                len(plan.skip), total, ", ".join(plan.skip_names),
            )
        for node in plan.run:
            self._logger.info("Will run %s: %s", node.name, plan.reasons[node.name])
        for name, reason in plan.left_out.items():
            self._logger.warning("Left out %s: %s", name, reason)
        self._manifest.cache.prune()
        self._save_code_fingerprints()
        self._manifest.save()  # keeps the freshly hashed stats and code fingerprints
        if not plan.run:
            self._logger.info("Nothing to run: every output is up to date (kedro run --full forces a run).")
            return {}
        return super().run(pipeline.only_nodes(*plan.run_names), catalog, hook_manager, run_id)

    def _record(self, node: Node, catalog: Any, left_out: str | None = None) -> None:
        inputs = self._inputs_fp(node, catalog)
        self._keys[node.name] = self._key(node, inputs)
        record = {
            "code": self._code_fp(node),
            "inputs": inputs,
            "outputs": {} if left_out else self._outputs_fp(node, catalog),
            "key": self._keys[node.name],
        }
        if left_out:
            record["left_out"] = left_out
        self._manifest.record(node.name, record)

    def _run(
        self, pipeline: Pipeline, catalog: Any, hook_manager: Any = None, run_id: str | None = None
    ) -> None:
        node_logger = logging.getLogger("kedro.pipeline.node")
        node_logger.addFilter(_not_a_left_out_stage)
        try:
            self._run_nodes(pipeline, catalog, hook_manager, run_id)
        finally:
            node_logger.removeFilter(_not_a_left_out_stage)

    def _run_nodes(self, pipeline: Pipeline, catalog: Any, hook_manager: Any, run_id: str | None) -> None:
        nodes = pipeline.nodes
        load_counts = Counter(chain.from_iterable(n.inputs for n in nodes))
        done: list[Node] = []
        for node in nodes:
            blocked = self._blocked_by(node, catalog)
            if blocked:
                self._leave_out(node, blocked, self.last_plan, log=True)
                continue
            self._manifest.invalidate(node.name)
            for name in node.inputs:
                if _dataset_of(name) in self._unavailable:  # optional (else blocked): read as absent
                    get_dataset(catalog, name).treat_as_absent()
            try:
                Task(node=node, catalog=catalog, hook_manager=hook_manager, is_async=self._is_async,
                     run_id=run_id).execute()
            except StageSkipped as skipped:
                self._leave_out(node, skipped.reason, self.last_plan, log=True)
                self._record(node, catalog, left_out=skipped.reason)
                continue
            except Exception:
                self._suggest_resume_scenario(pipeline, done, catalog)
                raise
            self._record(node, catalog)  # only now: every output is saved
            done.append(node)
            self._logger.info("Completed %d out of %d tasks", len(done), len(nodes))
            self._release_datasets(node, catalog, load_counts, pipeline)
