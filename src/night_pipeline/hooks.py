"""Project hooks: one run at a time with nothing half-written (``RunGuardHooks``), per-node run
timings (``RunTimingsHooks``), and the session facts the runners need.

``RunGuardHooks``, before the pipeline runs (``tryfirst``: before any other hook touches the data
folder) and until it ends, failed or not:

- locks ``data_root`` (``night_pipeline.run_lock``): a second run on the same data folder is
  refused with a message naming the holder; a killed run's lock is taken over;
- removes what killed runs left (``night_pipeline.atomic.remove_stray_temporaries``);
- points ``tempfile`` (and ``TMPDIR``, for worker processes) at ``<data_root>/.tmp``, so the
  temporary folders of libraries and nodes (the map build's) live under the data folder and the
  next run empties them;
- makes every dataset the pipeline saves write atomically
  (``night_pipeline.datasets.atomic_saves``).

``RunTimingsHooks`` writes ``<data_root>/08_reporting/run_timings.csv`` after every node and
at the end of every run (also a failed one), one row per node of the pipeline that was asked for:

    run_id, node, pipeline, status, wall_s, cpu_s, peak_rss_mb, started

- ``status``: ``run``, ``skipped`` (the incremental runner found it up to date), ``failed``,
  ``not_run`` (the run failed before it) or ``not_recorded`` (another runner ran it where the
  hooks of this process do not see it, e.g. ``ParallelRunner``). Until the run ends, ``running``
  (started, here or in the incremental runner's pool, not finished: its wall time so far) and
  ``pending`` (not started, or running where this process does not hear of it, a Dask worker):
  what a run stopped by Ctrl-C, SIGTERM or a kill leaves, since no hook sees those stops;
- ``wall_s``: from loading the node's first input to saving its last output;
- ``cpu_s``: CPU time of the process and of the child processes that finished meanwhile
  (worker pools of the node);
- ``peak_rss_mb``: the largest resident memory of the process and its children, sampled every
  50 ms while the node ran;
- ``pipeline``: the smallest registered pipeline holding the node (its stage).

Beside it, ``environment.json``: the versions of the libraries the data folder's outputs were
made with, and any earlier ones whose outputs still stand (``night_pipeline.environment``),
since the tables depend on them.

``parse_stage_budgets`` and ``compare_with_budgets`` check a run's totals per stage against the
README's table "Stage budgets of conf/base".
"""

from __future__ import annotations

import csv
import json
import logging
import os
import re
import resource
import tempfile
import threading
import time
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from kedro.framework.hooks import hook_impl

from night_pipeline.atomic import AtomicFile, remove_stray_temporaries, scratch_folder

logger = logging.getLogger(__name__)

COLUMNS = ["run_id", "node", "pipeline", "status", "wall_s", "cpu_s", "peak_rss_mb", "started"]
TIMINGS_FILE = os.path.join("08_reporting", "run_timings.csv")
ENVIRONMENT_FILE = os.path.join("08_reporting", "environment.json")
AGGREGATES = {"__default__"}


def _cpu_seconds() -> float:
    own = time.process_time()
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own + kids.ru_utime + kids.ru_stime


def _rss_bytes() -> int:
    try:
        import psutil

        proc = psutil.Process()
        total = proc.memory_info().rss
        for child in proc.children(recursive=True):
            try:
                total += child.memory_info().rss
            except psutil.Error:
                pass
        return total
    except Exception:  # noqa: BLE001  (no psutil: the process alone, from /proc)
        try:
            with open("/proc/self/statm") as fh:
                return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
        except OSError:
            return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


class _Sampler(threading.Thread):
    """Samples resident memory every ``interval`` s into the peaks of the nodes running."""

    def __init__(self, interval: float = 0.05):
        super().__init__(daemon=True, name="run-timings-rss")
        self.interval = interval
        self.active: dict[str, int] = {}
        self.lock = threading.Lock()
        self.stopped = threading.Event()

    def start_node(self, name: str) -> None:
        rss = _rss_bytes()
        with self.lock:
            self.active[name] = rss

    def stop_node(self, name: str) -> int:
        rss = _rss_bytes()
        with self.lock:
            return max(self.active.pop(name, 0), rss)

    def run(self) -> None:
        while not self.stopped.wait(self.interval):
            rss = _rss_bytes()
            with self.lock:
                for name in self.active:
                    self.active[name] = max(self.active[name], rss)


def _pipeline_packages(package: str = "night_pipeline") -> set[str]:
    """Names of the pipeline packages under ``<package>.pipelines`` (what find_pipelines finds)."""
    import importlib.util

    spec = importlib.util.find_spec(f"{package}.pipelines")
    if spec is None or not spec.submodule_search_locations:
        return set()
    return {
        p.name
        for loc in spec.submodule_search_locations
        for p in Path(loc).iterdir()
        if p.is_dir() and (p / "__init__.py").is_file()
    }


def stage_of_nodes(pipelines: dict[str, Any], packages: set[str] | None = None) -> dict[str, str]:
    """``node name -> the smallest registered pipeline holding it`` (``__default__`` left out).

    Ties (``from_ingestion`` holds as many nodes as ``ingestion`` when only those two are
    loaded) go to a pipeline that is a package under ``pipelines/``.
    """
    packages = _pipeline_packages() if packages is None else packages
    owner: dict[str, tuple[int, int, str]] = {}
    for pname, pipe in pipelines.items():
        if pname in AGGREGATES:
            continue
        rank = (len(pipe.nodes), 0 if pname in packages else 1, pname)
        for node in pipe.nodes:
            if node.name not in owner or rank < owner[node.name]:
                owner[node.name] = rank
    return {name: rank[2] for name, rank in owner.items()}


def data_root_of(context: Any) -> str:
    """The session's ``globals:data_root`` (``data`` when the globals do not say)."""
    try:
        globals_ = context.config_loader["globals"]
    except Exception:  # noqa: BLE001
        globals_ = {}
    return str(globals_.get("data_root", "data"))


def _is_local(path: str) -> bool:
    return "://" not in path or path.startswith("file://")


class RunGuardHooks:
    """Locks the data folder for the run, cleans what killed runs left, keeps the run's temporary
    folders under it and makes the catalog's saves atomic (the module's docstring)."""

    def __init__(self) -> None:
        self.data_root: str | None = None
        self._lock: Any = None
        self._tempdir: tuple[str | None, str | None] | None = None

    @hook_impl
    def after_context_created(self, context: Any) -> None:
        self.data_root = data_root_of(context)

    @hook_impl(tryfirst=True)
    def before_pipeline_run(self, run_params: dict[str, Any], pipeline: Any, catalog: Any) -> None:
        from night_pipeline.run_lock import acquire_run_lock

        root = self.data_root or "data"
        if not _is_local(root):
            logger.info("data_root %s is not a local folder: no run lock, saves as its store makes them",
                        root)
            return
        root = root.removeprefix("file://")
        self._lock = acquire_run_lock(root)
        try:
            remove_stray_temporaries(root)
            self._use_scratch(str(scratch_folder(root).resolve()))
            make_catalog_saves_atomic(catalog, pipeline.all_outputs())
        except BaseException:
            self._end()
            raise

    def _use_scratch(self, folder: str) -> None:
        self._tempdir = (tempfile.tempdir, os.environ.get("TMPDIR"))
        tempfile.tempdir = folder
        os.environ["TMPDIR"] = folder  # worker processes (spawned, Dask's) compute theirs from it

    @hook_impl(trylast=True)
    def after_pipeline_run(self) -> None:
        self._end()

    @hook_impl(trylast=True)
    def on_pipeline_error(self) -> None:
        self._end()

    def _end(self) -> None:
        if self._tempdir is not None:
            tempfile.tempdir, tmpdir = self._tempdir
            if tmpdir is None:
                os.environ.pop("TMPDIR", None)
            else:
                os.environ["TMPDIR"] = tmpdir
            self._tempdir = None
        if self._lock is not None:
            self._lock.release()
            self._lock = None


def make_catalog_saves_atomic(catalog: Any, names: set[str]) -> list[str]:
    """Make the saves of the catalog's datasets ``names`` atomic; the persisted ones it cannot
    reach (remote, or writing in a way of their own), which keep their own way (logged)."""
    from kedro.io import MemoryDataset

    from night_pipeline.datasets.atomic_saves import make_saves_atomic

    left = []
    for name in sorted(names):
        if name not in catalog:
            continue  # an in-memory dataset the runner makes
        dataset = catalog.get(name)
        if not isinstance(dataset, MemoryDataset) and not make_saves_atomic(dataset):
            left.append(name)
    if left:
        logger.info("saved as their dataset saves them (not through a temporary name): %s", ", ".join(left))
    return left


class RunTimingsHooks:
    """Writes ``run_timings.csv`` per run (under the session's ``data_root``)."""

    def __init__(self) -> None:
        self.data_root: str | None = None
        self._reset()

    def _reset(self) -> None:
        self.rows: dict[str, dict[str, Any]] = {}
        self.open: dict[str, dict[str, Any]] = {}
        self.pipeline_nodes: list[str] = []
        self.stages: dict[str, str] = {}
        self.default_nodes: set[str] = set()  # empty: no registered project, never "remade everything"
        self.run_id = ""
        self.unseen = "skipped"
        self.sampler: _Sampler | None = None
        self.remote: dict[str, dict] = {}  # node -> timings of a node run in another process
        self.remote_started: dict[str, dict] = {}  # node -> when it started in another process

    def record_remote_node(self, report: dict) -> None:
        """A node that ran in a worker process (the Dask runner and the incremental runner's pool
        hand its timings over)."""
        self.remote[report["node"]] = report
        self._write_progress()

    def record_remote_start(self, report: dict) -> None:
        """A node that started in a worker process (the incremental runner's pool says so): running
        until its timings come."""
        self.remote_started[report["node"]] = {
            "t0": time.perf_counter(), "started": datetime.now(UTC).isoformat(timespec="seconds"),
        }
        self._write_progress()

    def record_remote_left_out(self, report: dict) -> None:
        """A node its worker process left out (``StageSkipped``): ``left_out``, as here."""
        state = self.remote_started.pop(report["node"], None)
        wall = 0.0 if state is None else round(time.perf_counter() - state["t0"], 4)
        self.rows[report["node"]] = {"node": report["node"], "status": "left_out", "wall_s": wall,
                                     "cpu_s": 0.0, "peak_rss_mb": 0.0,
                                     "started": "" if state is None else state["started"]}
        self._write_progress()

    # -- session
    @hook_impl
    def after_context_created(self, context: Any) -> None:
        self.data_root = data_root_of(context)

    @hook_impl
    def before_pipeline_run(self, run_params: dict[str, Any], pipeline: Any, catalog: Any) -> None:
        self._reset()
        self.run_id = str(run_params.get("run_id") or run_params.get("session_id") or "")
        # nodes no hook saw were skipped by the incremental runner; with another runner (e.g.
        # ParallelRunner, whose nodes run in other processes) they are only "not recorded"
        self.unseen = "skipped" if "Incremental" in str(run_params.get("runner", "")) else "not_recorded"
        self.pipeline_nodes = [n.name for n in pipeline.nodes]
        try:
            from kedro.framework.project import pipelines

            from night_pipeline.pipelines import stage_pipelines

            # every stage beside what the run loaded: a composite run alone (``--pipelines
            # from_ingestion``) still books each node to its stage
            self.stages = stage_of_nodes({**stage_pipelines(), **dict(pipelines)})
            self.default_nodes = {n.name for n in pipelines["__default__"].nodes}
        except Exception:  # noqa: BLE001
            self.stages, self.default_nodes = {}, set()
        self.sampler = _Sampler()
        self.sampler.start()

    # -- nodes
    def _start(self, node: Any) -> None:
        if node.name in self.open or node.name in self.rows:
            return
        self.open[node.name] = {
            "t0": time.perf_counter(),
            "c0": _cpu_seconds(),
            "started": datetime.now(UTC).isoformat(timespec="seconds"),
            "saved": set(),
        }
        if self.sampler is not None:
            self.sampler.start_node(node.name)
        self._write_progress()

    def _finish(self, node: Any, status: str) -> None:
        state = self.open.pop(node.name, None)
        if state is None:
            return
        peak = self.sampler.stop_node(node.name) if self.sampler is not None else _rss_bytes()
        self.rows[node.name] = {
            "node": node.name,
            "status": status,
            "wall_s": round(time.perf_counter() - state["t0"], 4),
            "cpu_s": round(_cpu_seconds() - state["c0"], 4),
            "peak_rss_mb": round(peak / 2**20, 1),
            "started": state["started"],
        }
        self._write_progress()

    @hook_impl
    def before_dataset_loaded(self, dataset_name: str, node: Any) -> None:
        self._start(node)

    @hook_impl
    def before_node_run(self, node: Any) -> None:
        self._start(node)

    @hook_impl
    def after_node_run(self, node: Any) -> None:
        if not node.outputs:
            self._finish(node, "run")

    @hook_impl
    def after_dataset_saved(self, dataset_name: str, node: Any) -> None:
        state = self.open.get(node.name)
        if state is None:
            return
        state["saved"].add(dataset_name)
        if state["saved"] >= set(node.outputs):
            self._finish(node, "run")

    @hook_impl
    def on_node_error(self, error: Exception, node: Any) -> None:
        from night_pipeline.stages import StageSkipped

        self._finish(node, "left_out" if isinstance(error, StageSkipped) else "failed")

    # -- end of run
    @hook_impl
    def after_pipeline_run(self) -> None:
        self._write(failed=False)

    @hook_impl
    def on_pipeline_error(self) -> None:
        self._write(failed=True)

    def _table(self, rest: str, running: dict[str, dict] | None = None) -> list[dict]:
        """One row per node of the pipeline: those finished, here or in a worker process, then
        ``running`` ones, the others with status ``rest``."""
        remote = {
            name: {
                "node": name, "status": "run", "wall_s": round(report["wall_s"], 4),
                "cpu_s": round(report["cpu_s"], 4), "peak_rss_mb": round(report["peak_rss_mb"], 1),
                "started": report.get("started", ""),
            }
            for name, report in self.remote.items()
        }
        rows = []
        for name in self.pipeline_nodes:
            row = self.rows.get(name) or remote.get(name) or (running or {}).get(name) or {
                "node": name, "status": rest, "wall_s": 0.0, "cpu_s": 0.0, "peak_rss_mb": 0.0, "started": "",
            }
            rows.append({**row, "run_id": self.run_id, "pipeline": self.stages.get(name, "")})
        return rows

    def _unfinished(self, status: str) -> dict[str, dict]:
        """Rows, with status ``status`` and their times so far, of the nodes started here and not
        finished, and of those a worker process started and has not reported on (their CPU time
        is the worker's, unknown here)."""
        now, cpu = time.perf_counter(), _cpu_seconds()
        started = {n: {**st, "c0": None} for n, st in self.remote_started.items() if n not in self.remote}
        started.update(self.open)
        return {
            name: {"node": name, "status": status, "wall_s": round(now - st["t0"], 4),
                   "cpu_s": 0.0 if st["c0"] is None else round(cpu - st["c0"], 4),
                   "peak_rss_mb": 0.0, "started": st["started"]}
            for name, st in started.items()
        }

    def _write_progress(self) -> None:
        """The table as the run stands (kept only until the run's end writes its own)."""
        if not self.pipeline_nodes:
            return  # no run began (a node timed outside a session)
        try:
            write_timings(Path(self.data_root or "data") / TIMINGS_FILE,
                          self._table("pending", self._unfinished("running")))
        except OSError as exc:
            logger.warning("Could not write the run's timings so far: %s", exc)

    def _write(self, failed: bool) -> None:
        if self.sampler is not None:
            self.sampler.stopped.set()
        for name in list(self.open):  # started, never finished
            self._finish(type("N", (), {"name": name})(), "failed")
        # a node that started in a worker and never reported failed there (or was stopped); the
        # ones started here were just finished as failed
        rows = self._table("not_run" if failed else self.unseen, self._unfinished("failed"))
        path = Path(self.data_root or "data") / TIMINGS_FILE
        try:
            write_timings(path, rows)
        except OSError as exc:
            logger.warning("Could not write %s: %s", path, exc)
            return
        ran = [r for r in rows if r["status"] == "run"]
        logger.info(
            "Run timings: %d nodes run (%.1f s), %d skipped -> %s",
            len(ran), sum(r["wall_s"] for r in ran), sum(r["status"] == "skipped" for r in rows), path,
        )
        done = {r["node"] for r in rows if r["status"] in ("run", "left_out")}
        write_environment(Path(self.data_root or "data") / ENVIRONMENT_FILE, len(ran),
                          remade_everything=bool(self.default_nodes) and self.default_nodes <= done)


def write_environment(path: Path, nodes_run: int, remade_everything: bool) -> None:
    """``environment.json`` beside the timings: the libraries the data folder's outputs were made
    with (``night_pipeline.environment.record_run``), with a warning when earlier runs' outputs
    made with other ones still stand."""
    from night_pipeline.environment import library_versions, record_run

    previous = None
    if path.is_file():
        try:
            previous = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            logger.warning("%s is not readable (%s): written afresh", path, exc)
        else:
            if not (isinstance(previous, dict) and isinstance(previous.get("libraries"), dict)):
                logger.warning("%s holds no 'libraries' mapping: written afresh", path)
                previous = None
    record, changed = record_run(library_versions(), nodes_run, remade_everything, previous)
    if record is None:
        return
    if changed:
        logger.warning(
            "Outputs of earlier runs with other libraries (%s) stand beside this run's: the tables may "
            "mix environments; `kedro run --full` remakes every output with these. (%s)",
            ", ".join(f"{k} {a} -> {b}" for k, (a, b) in changed.items()), path,
        )
    try:
        with AtomicFile(path, "w") as fh:
            json.dump(record, fh, indent=1)
            fh.write("\n")
    except OSError as exc:
        logger.warning("Could not write %s: %s", path, exc)


def write_timings(path: str | os.PathLike, rows: list[dict[str, Any]]) -> None:
    """Write the rows atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with AtomicFile(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows({k: r.get(k, "") for k in COLUMNS} for r in rows)


_DURATION = re.compile(r"^\s*([0-9]*\.?[0-9]+)\s*(s|sec|min|h)\b", re.IGNORECASE)


def parse_stage_budgets(readme: str, heading: str = "Stage budgets of") -> dict[str, float]:
    """The README's stage budget table as ``{stage: seconds}`` (the total row left out).

    Reads the first Markdown table after a heading containing ``heading``; cells like
    ``1.5 min``, ``30 s`` or ``0.5 h``.
    """
    lines = readme.splitlines()
    headings = (i for i, line in enumerate(lines) if line.lstrip().startswith("#") and heading in line)
    start = next(headings, None)
    if start is None:
        raise ValueError(f"no heading containing {heading!r} in the README")
    budgets: dict[str, float] = {}
    in_table = False
    for line in lines[start + 1:]:
        if not line.strip().startswith("|"):
            if in_table:
                break
            if line.lstrip().startswith("#"):
                break
            continue
        in_table = True
        cells = [c.strip().strip("*` ") for c in line.strip().strip("|").split("|")]
        if len(cells) < 2 or set(cells[1]) <= {"-", ":", " "}:
            continue
        match = _DURATION.match(cells[1])
        if not match or cells[0].lower() in {"total", "stage"}:
            continue
        value, unit = float(match.group(1)), match.group(2).lower()
        budgets[cells[0]] = value * {"s": 1, "sec": 1, "min": 60, "h": 3600}[unit]
    if not budgets:
        raise ValueError(f"the table under {heading!r} holds no budgets")
    return budgets


def compare_with_budgets(rows: list[dict[str, Any]], budgets: dict[str, float]) -> list[dict[str, Any]]:
    """Per stage: seconds spent by the nodes that ran, the budget, and whether it was kept.

    Stages with any skipped node are reported with ``complete=False`` (their total means
    nothing); stages without a budget get ``budget_s=None``.
    """
    totals: dict[str, float] = {}
    complete: dict[str, bool] = {}
    for row in rows:
        stage = row.get("pipeline") or ""
        totals[stage] = totals.get(stage, 0.0) + float(row.get("wall_s") or 0.0)
        complete[stage] = complete.get(stage, True) and row.get("status") == "run"
    out = []
    for stage in sorted(totals):
        budget = budgets.get(stage)
        out.append({
            "stage": stage,
            "wall_s": round(totals[stage], 2),
            "budget_s": budget,
            "complete": complete[stage],
            "within": None if budget is None else totals[stage] <= budget,
        })
    return out
