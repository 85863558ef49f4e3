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

Files a node reads beside the catalog — named by a parameter (``annotation.sources``, a
``pretrained_weights`` checkpoint) or by its data (frames under a folder symlinked outside
raw_root) — are declared by the code that opens them (:mod:`night_pipeline.incremental.reads`)
and fingerprinted with the node's record: a changed, added or deleted one re-runs the node.

Once planned, the outputs of every node the run will remake are marked *unfinished* in the
manifest, each unmarked when its node is recorded. A run that fails or is stopped leaves the
outputs it did not remake marked, and a cut run (``--pipelines``, ``--nodes``, ``--from-nodes``)
that reads one of them without making it is refused, naming the dataset and the node: the file
on disk is an earlier run's, made from other inputs.

A node that raises :class:`~night_pipeline.stages.StageSkipped` (its stage needs labels or poses
the data lacks) is *left out*, not failed: the runner logs one INFO line with the reason, records the
decision (a rerun with the same inputs leaves it out again without running it), and leaves out
every node that needs one of its outputs. A node tagged ``reads_absent_inputs`` whose input is an
``OptionalDataset`` made by a left-out node runs and reads that input as absent (never a stale
file of an earlier run).
"""

from __future__ import annotations

import logging
import os
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from itertools import chain
from pathlib import Path
from typing import TYPE_CHECKING, Any

from kedro.pipeline import Pipeline
from kedro.runner import SequentialRunner
from kedro.runner.task import Task

from night_pipeline import checks
from night_pipeline.incremental import reads
from night_pipeline.incremental.codehash import callable_identity, function_fingerprint, source_stamp
from night_pipeline.incremental.fingerprint import combine
from night_pipeline.incremental.manifest import Manifest
from night_pipeline.parallel import MULTICORE
from night_pipeline.runners._datasets import FILES, MEMORY, PARAMS, UNKNOWN, fingerprint, get_dataset, kind_of
from night_pipeline.stages import READS_ABSENT, StageSkipped

if TYPE_CHECKING:
    from kedro.pipeline.node import Node

MANIFEST_NAME = os.path.join(".incremental", "manifest.json")

logger = logging.getLogger(__name__)


def _dataset_of(name: str) -> str:
    """``x`` for a transcoded ``x@plot`` / ``x@png``: one dataset saved and read two ways."""
    return name.split("@", 1)[0]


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
        workers: processes that run nodes at the same time (``--runner-params workers=2``;
            ``auto``: one per CPU core). Above 1, every node whose inputs and outputs are all
            persisted runs in one of ``workers`` spawned processes as soon as the nodes it reads
            from are done; a node that reads or makes in-memory data runs in this process. A node
            tagged ``multicore`` (it spreads its own work over every core) runs alone.
    """

    def __init__(  # noqa: PLR0913  (Kedro hands runner parameters over as keywords, one per option)
        self,
        is_async: bool = False,
        *,
        force: bool = False,
        manifest_path: str | os.PathLike | None = None,
        packages: tuple[str, ...] | list[str] | str | None = None,
        source_pipeline: Pipeline | None = None,
        workers: int | str = 1,
    ):
        super().__init__(is_async=is_async)
        # from the command line a count arrives as text ("2")
        self.workers = checks.workers("workers (--runner-params)",
                                      int(workers) if str(workers).isdigit() else workers)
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
        self.node_reports: dict[str, dict] = {}  # node -> where and how long, for nodes run in a worker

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
        # made outside this (cut) pipeline by a node left out when last planned: absent, whatever
        # file an earlier run left there (--pipelines or --from-nodes after a full run)
        made_here = {_dataset_of(d) for n in nodes for d in n.outputs}
        self._unavailable = {d: n for d, n in self._manifest.left_out_outputs.items() if d not in made_here}
        self._refuse_unfinished_inputs(nodes, made_here)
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
        for node in plan.skip:  # up to date: what an earlier run left marked unfinished is current
            self._manifest.settled(node.name)
        self.last_plan = plan
        return plan

    def _refuse_unfinished_inputs(self, nodes: list[Node], made_here: set[str]) -> None:
        """A cut run (``--pipelines``, ``--from-nodes``) must not read what a node outside it
        started to make and did not finish (it failed or was killed): the file on disk is an
        earlier run's, made from other inputs."""
        unfinished = self._manifest.unfinished_outputs
        readers: dict[str, list[str]] = {}
        for node in nodes:
            for name in node.inputs:
                if _dataset_of(name) in unfinished and _dataset_of(name) not in made_here:
                    readers.setdefault(_dataset_of(name), []).append(node.name)
        if readers:
            what = "; ".join(
                f"'{d}' (read by {', '.join(r)}): the last run that was to remake it failed or was "
                f"stopped before '{unfinished[d]}' finished"
                for d, r in readers.items()
            )
            raise RuntimeError(
                f"This run reads outputs a node outside it did not finish making, so the files on disk "
                f"are an earlier run's, out of date: {what}. Run `kedro run` (or `kedro run --to-outputs "
                f"{','.join(readers)}`) to make them first."
            )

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
            self._manifest.left_out_outputs[_dataset_of(name)] = node.name
        self._manifest.settled(node.name)  # read as absent from now on, not as unfinished
        if log:
            self._logger.info("Left out %s: %s", node.name, reason)
            self._manifest.save()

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
        for entry, fp in record.get("reads", {}).items():
            now = reads.fingerprint(entry, self._manifest.cache)
            if now != fp:
                return f"{reads.describe(entry)}, which it read, {'is missing' if now is None else 'changed'}"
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
            self._logger.info("Left out %s: %s", name, reason)
        self._manifest.cache.prune()
        self._save_code_fingerprints()
        self._manifest.save()  # keeps the freshly hashed stats and code fingerprints
        if not plan.run:
            self._logger.info("Nothing to run: every output is up to date (kedro run --full forces a run).")
            return {}
        # out of date from now on, until each node is recorded: a run that fails or is stopped
        # before reaching a node leaves its outputs marked (a cut run will not read them)
        self._manifest.planned({_dataset_of(d): n.name for n in plan.run for d in n.outputs})
        return super().run(pipeline.only_nodes(*plan.run_names), catalog, hook_manager, run_id)

    def _record(self, node: Node, catalog: Any, left_out: str | None = None,
                read: Iterable[str] = ()) -> None:
        inputs = self._inputs_fp(node, catalog)
        self._keys[node.name] = self._key(node, inputs)
        record = {
            "code": self._code_fp(node),
            "inputs": inputs,
            "outputs": {} if left_out else self._outputs_fp(node, catalog),
            "key": self._keys[node.name],
        }
        if read:  # files it read beside the catalog (night_pipeline.incremental.reads)
            cache = self._manifest.cache
            record["reads"] = {entry: reads.fingerprint(entry, cache) for entry in sorted(read)}
        if left_out:
            record["left_out"] = left_out
        else:
            for name in node.outputs:
                self._manifest.left_out_outputs.pop(_dataset_of(name), None)
        self._manifest.record(node.name, record)

    def _run(
        self, pipeline: Pipeline, catalog: Any, hook_manager: Any = None, run_id: str | None = None
    ) -> None:
        from night_pipeline.runners._worker import left_out_stages_unlogged

        with left_out_stages_unlogged():
            self._run_nodes(pipeline, catalog, hook_manager, run_id)

    def _run_nodes(self, pipeline: Pipeline, catalog: Any, hook_manager: Any, run_id: str | None) -> None:
        if self.workers > 1 and sum(self._in_worker(n, catalog) for n in pipeline.nodes) > 1:
            self._run_nodes_in_pool(pipeline, catalog, hook_manager, run_id)
            return
        nodes = pipeline.nodes
        load_counts = Counter(chain.from_iterable(n.inputs for n in nodes))
        done: list[Node] = []
        for node in nodes:
            if not self._prepare(node, catalog):
                continue
            try:
                with reads.collecting() as read:
                    Task(node=node, catalog=catalog, hook_manager=hook_manager, is_async=self._is_async,
                         run_id=run_id).execute()
            except StageSkipped as skipped:
                self._left_out_while_running(node, catalog, skipped)
                continue
            except Exception:
                self._suggest_resume_scenario(pipeline, done, catalog)
                raise
            self._finished(node, catalog, done, pipeline, load_counts, read)

    def _prepare(self, node: Node, catalog: Any) -> bool:
        """Before ``node`` starts: ``False`` when it cannot run (left out), else its record is
        removed and every input a left-out node would make is read as absent."""
        blocked = self._blocked_by(node, catalog)
        if blocked:
            self._leave_out(node, blocked, self.last_plan, log=True)
            return False
        self._manifest.start(node.name, [_dataset_of(name) for name in node.outputs])
        for name in node.inputs:
            if _dataset_of(name) in self._unavailable:  # optional (else blocked): read as absent
                get_dataset(catalog, name).treat_as_absent()
        return True

    def _left_out_while_running(self, node: Node, catalog: Any, skipped: StageSkipped) -> None:
        self._leave_out(node, skipped.reason, self.last_plan, log=True)
        self._record(node, catalog, left_out=skipped.reason)

    def _finished(  # noqa: PLR0913, PLR0917  (the node, what it read, and the run's progress)
        self, node: Node, catalog: Any, done: list[Node], pipeline: Pipeline, load_counts: Counter,
        read: Iterable[str],
    ) -> None:
        self._record(node, catalog, read=read)  # only now: every output is saved
        done.append(node)
        self._logger.info("Completed %d out of %d tasks", len(done), len(pipeline.nodes))
        self._release_datasets(node, catalog, load_counts, pipeline)

    def _in_worker(self, node: Node, catalog: Any) -> bool:
        """Whether ``node`` can run in another process: nothing it reads or makes lives only in
        this process's memory."""
        return all(kind_of(catalog, name) != MEMORY for name in (*node.inputs, *node.outputs))

    def _run_nodes_in_pool(
        self, pipeline: Pipeline, catalog: Any, hook_manager: Any, run_id: str | None
    ) -> None:
        """The nodes in topological order, each started as soon as the nodes it reads from are
        done: persisted ones in a pool of ``workers`` spawned processes (fresh interpreters, so no
        thread pool or random state is inherited), in-memory ones here. Results do not depend on
        the order: each node reads only its inputs and seeds itself."""
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
        from multiprocessing import get_context

        from kedro.framework.project import LOGGING, PACKAGE_NAME

        from night_pipeline.runners._worker import configure_worker, hand_to_hooks

        nodes = pipeline.nodes
        deps = pipeline.node_dependencies
        load_counts = Counter(chain.from_iterable(n.inputs for n in nodes))
        todo = list(nodes)  # topological order: the first ready node is the one a sequential run takes
        settled: set[Node] = set()  # done or left out
        done: list[Node] = []
        running: dict[Any, Node] = {}
        failure: BaseException | None = None
        pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=get_context("spawn"),
                                   initializer=configure_worker, initargs=(PACKAGE_NAME, LOGGING))
        try:
            while (todo and failure is None) or running:
                started = False
                ready = [n for n in todo if deps[n] <= settled] if failure is None else []
                for node in startable(ready, running.values(), self.workers):
                    todo.remove(node)
                    started = True
                    if not self._prepare(node, catalog):
                        settled.add(node)
                        continue
                    if self._in_worker(node, catalog):
                        running[self._submit(pool, node, catalog, run_id)] = node
                        hand_to_hooks(hook_manager, {"node": node.name}, "record_remote_start")
                        self._logger.info("Started %s in a worker process", node.name)
                        continue
                    try:  # here, while the workers go on
                        with reads.collecting() as read:
                            Task(node=node, catalog=catalog, hook_manager=hook_manager,
                                 is_async=self._is_async, run_id=run_id).execute()
                    except StageSkipped as skipped:
                        self._left_out_while_running(node, catalog, skipped)
                    except Exception as exc:  # noqa: BLE001  (raised once the running nodes are in)
                        failure = exc
                    else:
                        self._finished(node, catalog, done, pipeline, load_counts, read)
                    settled.add(node)
                    break  # what it made may have readied others
                if started:
                    continue
                if not running:
                    if todo and failure is None:
                        names = [n.name for n in todo]
                        raise RuntimeError(f"cannot schedule {names}: what they read never finished")
                    break
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in sorted(finished, key=lambda f: nodes.index(running[f])):
                    node = running.pop(future)
                    settled.add(node)
                    try:
                        report = future.result()
                    except StageSkipped as skipped:
                        self._left_out_while_running(node, catalog, skipped)
                        hand_to_hooks(hook_manager, {"node": node.name}, "record_remote_left_out")
                        continue
                    except Exception as exc:  # noqa: BLE001  (the other running nodes still finish and are recorded)
                        self._logger.error("Node %s failed in its worker: %s", node.name, exc)
                        failure = failure or exc
                        continue
                    self.node_reports[node.name] = report
                    hand_to_hooks(hook_manager, report)
                    self._finished(node, catalog, done, pipeline, load_counts, report.get("reads", ()))
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        if failure is not None:
            self._suggest_resume_scenario(pipeline, done, catalog)
            raise failure

    def _submit(self, pool: Any, node: Node, catalog: Any, run_id: str | None) -> Any:
        """``node`` to the pool with a catalog of its own datasets, pickled now: a snapshot of their
        state (inputs read as absent) as it is when the node starts."""
        import pickle

        from kedro.io import DataCatalog

        from night_pipeline.runners._worker import run_pickled_node

        datasets = {name: get_dataset(catalog, name) for name in (*node.inputs, *node.outputs)}
        payload = pickle.dumps((node, DataCatalog(datasets=datasets), self._is_async, run_id))
        return pool.submit(run_pickled_node, payload)

def startable(ready: list[Node], running: Any, workers: int) -> list[Node]:
    """The ready nodes (in topological order) to start now beside ``running``: each keeps one core
    busy, or all ``workers`` when tagged ``multicore`` (then it runs alone). No overtaking: the first
    node that does not fit stops the list, so a node waiting for its cores is not starved."""
    def cores(node: Node) -> int:
        return workers if MULTICORE in node.tags else 1

    busy = sum(cores(n) for n in running)
    start = []
    for node in ready:
        if busy and busy + cores(node) > workers:
            break
        start.append(node)
        busy += cores(node)
    return start
