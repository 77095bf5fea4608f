"""Tasks: chunks of runs, each carrying the (pickled once) context of its map, and the worker
side of a task (its entry point, the per-process context cache and the watchdog that ends an
orphaned worker).

`run_task` is the worker entry point joblib / Dask ship to processes: it stays a module-level
function so workers can import it. A task holds many runs (the runner sizes them,
`mira.run.campaign`): one process round trip carries a chunk of records instead of one. A task
may carry a time budget (`Task.budget_s`): the worker starts no new run once the task has run
that long and hands the runs it did not start back (`TaskResult.left`), so the records of a
chunk reach the runner at most `budget_s` plus one run after the task started, whatever the
runner's estimate of the runs' length was.

Context: a task carries its map's `RunContext` (the map without caches, the missions the
campaign plans on it, the campaign's planners) as bytes, pickled once per map by the runner
(`TaskFactory`), and keyed by their hash; a worker unpickles a context the first time it
sees its key and keeps the last CONTEXT_CACHE of them (`task_context`), so later tasks on the
same map reuse the worker's copy (its map's untimed caches for validation and reference
included; the timed planning call always plans on a cache-free copy, `fresh_grid`).

Two test hooks, read by the runner from its environment when it builds tasks (never set
them outside tests): `MIRA_TEST_WORKER_EXIT=<run key>` makes a worker process (never the
runner itself) `os._exit` just before it runs that key, as a crashed or killed worker would;
`MIRA_TEST_RUN_DELAY_S=<seconds>` sleeps before every run, so a test can signal a campaign
while it is running.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import pickle
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mira.campaign.spec import Protocol, RunSpec
from mira.evaluate.mission import fresh_grid
from mira.run.one import campaign_planners, run_one

WORKER_EXIT_ENV = "MIRA_TEST_WORKER_EXIT"
RUN_DELAY_ENV = "MIRA_TEST_RUN_DELAY_S"
WORKER_EXIT_CODE = 70
"""Exit status of a worker the WORKER_EXIT_ENV hook ends."""
ORPHAN_EXIT_CODE = 3
"""Exit status of a worker whose runner died."""
WATCH_INTERVAL_S = 0.2
CONTEXT_CACHE = 8
"""Contexts (maps with their missions) a worker keeps unpickled, most recently used."""
CHUNK_TARGET_S = 0.5
"""The work the runner puts in one task, by its estimate of the runs' length: long enough to
make a round trip (a few ms) negligible, short enough to keep records flowing."""
CHUNK_BUDGET_S = 1.0
"""A task's time budget (`Task.budget_s`) at most: its worker starts no run after it."""
MIN_CHUNK_TARGET_S = 0.05
"""The target near a campaign's end, where chunks shrink so the workers finish together."""
MAX_CHUNK_RUNS = 64
"""Runs in one task at most (a worker that dies takes them all; they are rerun alone)."""
ESTIMATE_SAMPLES = 9
"""Recent run times per (algorithm, profile) whose median estimates the next one's."""


@dataclass(frozen=True)
class RunContext:
    """The part of a manifest a task needs (its maps and missions): small to ship."""

    experiment: str
    protocol: Protocol
    maps: dict
    missions: dict
    plugin_dir: str | None = None
    """Where the runs' plug-ins are imported from and their programs run (`activate_plugin`)."""
    planners: frozenset = frozenset()
    """The (algorithm, profile) pairs of the whole campaign: what a worker warms up first."""


@dataclass(frozen=True)
class FaultHooks:
    """The test hooks of a task (see the module docstring)."""

    exit_key: str | None = None
    delay_s: float = 0.0

    @classmethod
    def from_env(cls) -> FaultHooks | None:
        """The hooks set in this process's environment, None when there are none."""
        exit_key = os.environ.get(WORKER_EXIT_ENV) or None
        try:
            delay = max(0.0, float(os.environ.get(RUN_DELAY_ENV) or 0.0))
        except ValueError:
            delay = 0.0
        return cls(exit_key, delay) if exit_key or delay else None


@dataclass(frozen=True)
class Task:
    """A chunk of runs executed by one worker, one after the other."""

    context_key: str
    """Hash of `context_blob`: what a worker's context cache knows it by."""
    context_blob: bytes
    """The pickled `RunContext` the runs need (pickled once per map by the runner)."""
    runs: tuple[RunSpec, ...]
    measure_memory: bool = False
    runner_pid: int = 0
    """The runner's pid: a worker whose parent it is ends when it dies (`watch_parent`)."""
    hooks: FaultHooks | None = None
    budget_s: float | None = None
    """No run is started once the task has run this long (None: run them all); the runs not
    started come back in `TaskResult.left`. The first run always runs."""

    @property
    def context(self) -> RunContext:
        """The task's context (from this process's cache when it has it)."""
        return task_context(self)


@dataclass(frozen=True)
class TaskResult:
    """What a worker returns for a task."""

    records: list[dict]
    """One record per run it ran, in the task's order."""
    seconds: tuple[float, ...] = ()
    """Each of those runs' time in the worker (its `run_one` call, untimed steps included; a
    test hook's delay too)."""
    left: tuple[RunSpec, ...] = ()
    """The task's runs not started because its budget was spent: the runner hands them out
    again."""


_watched: int | None = None
_watch_lock = threading.Lock()
_contexts: OrderedDict[str, RunContext] = OrderedDict()
_contexts_lock = threading.Lock()


def watch_parent(parent_pid: int) -> None:
    """End this process (ORPHAN_EXIT_CODE) as soon as its parent `parent_pid` is gone: a
    daemon thread compares os.getppid() with it every WATCH_INTERVAL_S. Once per process."""
    global _watched
    with _watch_lock:
        if _watched is not None or parent_pid <= 0 or parent_pid == os.getpid():
            return
        if os.getppid() != parent_pid:  # the runner died before this worker got going
            os._exit(ORPHAN_EXIT_CODE)
        _watched = parent_pid

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(WATCH_INTERVAL_S)
        os._exit(ORPHAN_EXIT_CODE)

    threading.Thread(target=watch, name="mira-parent-watchdog", daemon=True).start()


def worker_init(runner_pid: int) -> None:
    """Loky worker initializer: watch the runner (the worker's parent)."""
    watch_parent(runner_pid)


def task_context(task: Task) -> RunContext:
    """The task's context: this process's copy when it has one, else unpickled (and kept, the
    CONTEXT_CACHE most recently used)."""
    key = task.context_key
    with _contexts_lock:
        ctx = _contexts.get(key)
        if ctx is not None:
            _contexts.move_to_end(key)
            return ctx
    ctx = pickle.loads(task.context_blob)  # noqa: S301 - the runner's own bytes
    with _contexts_lock:
        ctx = _contexts.setdefault(key, ctx)
        _contexts.move_to_end(key)
        while len(_contexts) > CONTEXT_CACHE:
            _contexts.popitem(last=False)
    return ctx


def clear_contexts() -> None:
    """Forget this process's cached contexts (the runner, after a campaign run in-process)."""
    with _contexts_lock:
        _contexts.clear()


def _before_run(task: Task, run: RunSpec) -> None:
    hooks = task.hooks
    if hooks is None:
        return
    if hooks.delay_s:
        time.sleep(hooks.delay_s)
    if hooks.exit_key == run.run_key and os.getpid() != task.runner_pid:
        os._exit(WORKER_EXIT_CODE)


def run_task(task: Task) -> TaskResult:
    """Worker entry point: the records of a chunk of runs, one after the other, until the
    task's budget is spent (the runs not started come back in `left`)."""
    if task.runner_pid and os.getppid() == task.runner_pid:
        watch_parent(task.runner_pid)  # a direct child of the runner (loky)
    context = task_context(task)
    records: list[dict] = []
    seconds: list[float] = []
    t0 = time.perf_counter()
    for i, run in enumerate(task.runs):
        if i and task.budget_s is not None and time.perf_counter() - t0 >= task.budget_s:
            return TaskResult(records, tuple(seconds), task.runs[i:])
        t_run = time.perf_counter()
        _before_run(task, run)
        records.append(run_one(context, run, task.measure_memory))
        seconds.append(time.perf_counter() - t_run)
    return TaskResult(records, tuple(seconds))


def _bare_map(fmap: Any) -> Any:
    """The frozen map with a cache-free grid (no clearance/components arrays pickled)."""
    if not dataclasses.is_dataclass(fmap):
        return fmap
    return dataclasses.replace(fmap, grid=fresh_grid(fmap.grid))


class TaskFactory:
    """Builds tasks for runs of one manifest; each map's context is pickled once."""

    def __init__(self, manifest: Any, measure_memory: bool = False,
                 plugin_dir: str | Path | None = None) -> None:
        """Hooks come from this process's environment (`FaultHooks.from_env`)."""
        self.manifest = manifest
        self.measure_memory = measure_memory
        self.plugin_dir = None if plugin_dir is None else str(plugin_dir)
        self.runner_pid = os.getpid()
        self.hooks = FaultHooks.from_env()
        self._maps: dict[str, Any] = {}
        self._blobs: dict[tuple, tuple[str, bytes]] = {}
        self._missions_of: dict[str, set[str]] | None = None
        self.planners = campaign_planners(manifest)

    def _map(self, map_id: str) -> Any:
        if map_id not in self._maps:
            self._maps[map_id] = _bare_map(self.manifest.maps[map_id])
        return self._maps[map_id]

    def _build(self, map_ids: set[str], mission_ids: set[str]) -> RunContext:
        m = self.manifest
        return RunContext(experiment=m.experiment, protocol=m.protocol,
                          maps={k: self._map(k) for k in sorted(map_ids) if k in m.maps},
                          missions={k: m.missions[k] for k in sorted(mission_ids)
                                    if k in m.missions},
                          plugin_dir=self.plugin_dir, planners=self.planners)

    def context(self, runs: Sequence[RunSpec]) -> RunContext:
        """The maps and missions `runs` need (a missing one stays missing: an error record)."""
        return self._build({r.map_id for r in runs}, {r.mission_id for r in runs})

    def _missions_on(self, map_id: str) -> set[str]:
        """The missions the manifest's runs plan on `map_id`."""
        if self._missions_of is None:
            self._missions_of = {}
            for r in getattr(self.manifest, "runs", ()):
                self._missions_of.setdefault(r.map_id, set()).add(r.mission_id)
        return self._missions_of.get(map_id, set())

    def shipped(self, runs: Sequence[RunSpec]) -> tuple[str, bytes]:
        """(key, pickled context) for `runs`: their maps with every mission the manifest
        plans on them (so the tasks of a map share one context), pickled once."""
        map_ids = frozenset(r.map_id for r in runs)
        common = set().union(*(self._missions_on(k) for k in map_ids))
        extra = frozenset(r.mission_id for r in runs) - common
        scope = (map_ids, extra)
        if scope not in self._blobs:
            blob = pickle.dumps(self._build(set(map_ids), common | extra),
                                protocol=pickle.HIGHEST_PROTOCOL)
            self._blobs[scope] = (hashlib.blake2b(blob, digest_size=16).hexdigest(), blob)
        return self._blobs[scope]

    def task(self, runs: Sequence[RunSpec], budget_s: float | None = None) -> Task:
        """One task over `runs` (with a time budget: see `Task.budget_s`)."""
        runs = tuple(runs)
        key, blob = self.shipped(runs)
        return Task(key, blob, runs, self.measure_memory, self.runner_pid, self.hooks,
                    budget_s)


class ChunkSizer:
    """How many runs the next task takes: runs of one map, in order, until their estimated
    time reaches the target (CHUNK_TARGET_S, less near the end: the pending work over twice
    the workers), at most MAX_CHUNK_RUNS. A run's estimate is the median of the last
    ESTIMATE_SAMPLES times of its (algorithm, profile) in the workers; a run of a kind not
    seen yet is a task of its own (a probe), so the first records come back at once.
    `fixed`: that many runs per task instead, with no budget."""

    def __init__(self, workers: int = 1, *, fixed: int | None = None,
                 target_s: float = CHUNK_TARGET_S, budget_s: float = CHUNK_BUDGET_S,
                 max_runs: int = MAX_CHUNK_RUNS) -> None:
        self.workers = max(1, int(workers))
        self.fixed = None if fixed is None else max(1, int(fixed))
        self.target_s, self.budget_cap_s, self.max_runs = target_s, budget_s, max(1, max_runs)
        self._samples: dict[tuple[str, str], deque[float]] = {}
        self._median: dict[tuple[str, str], float] = {}
        self.budget_s: float | None = None if self.fixed else budget_s
        """The budget of the last task taken (None with `fixed`)."""

    @staticmethod
    def _kind(run: RunSpec) -> tuple[str, str]:
        return run.algorithm, run.profile

    def observe(self, runs: Sequence[RunSpec], seconds: Sequence[float]) -> None:
        """Learn from the times `seconds` of `runs` (a worker's `TaskResult.seconds`)."""
        touched = set()
        for run, s in zip(runs, seconds, strict=False):
            kind = self._kind(run)
            self._samples.setdefault(kind, deque(maxlen=ESTIMATE_SAMPLES)).append(float(s))
            touched.add(kind)
        for kind in touched:
            ordered = sorted(self._samples[kind])
            self._median[kind] = ordered[len(ordered) // 2]

    def estimate(self, run: RunSpec) -> float | None:
        """The expected time of `run` in a worker, None for a kind not seen yet."""
        return self._median.get(self._kind(run))

    def _target(self, pending: int) -> float:
        if not self._median:
            return self.target_s
        typical = sorted(self._median.values())[len(self._median) // 2]
        tail = pending * typical / (2 * self.workers)
        return max(MIN_CHUNK_TARGET_S, min(self.target_s, tail))

    def take(self, queue: deque[RunSpec]) -> list[RunSpec]:
        """Pop the next task's runs from the front of `queue` (at least one when it is not
        empty); sets `budget_s` for that task."""
        if not queue:
            return []
        if self.fixed:
            return [queue.popleft() for _ in range(min(self.fixed, len(queue)))]
        target = self._target(len(queue))
        self.budget_s = min(self.budget_cap_s, 2 * target)
        map_id = queue[0].map_id
        chunk: list[RunSpec] = []
        cost = 0.0
        while queue and len(chunk) < self.max_runs and queue[0].map_id == map_id:
            est = self.estimate(queue[0])
            if chunk and (est is None or cost + est > target):
                break
            chunk.append(queue.popleft())
            cost += target if est is None else est
            if est is None:
                break
        return chunk


def chunk_sizes(n_runs: int, chunk_size: int | None = None) -> list[int]:
    """Task sizes: `chunk_size` runs each (default 1), the last one smaller."""
    size = max(1, int(chunk_size or 1))
    full, rest = divmod(max(0, n_runs), size)
    return [size] * full + ([rest] if rest else [])


def make_tasks(manifest: Any, runs: Sequence[RunSpec], chunk_size: int | None = None,
               measure_memory: bool = False) -> list[Task]:
    """Fixed-size chunks of runs grouped by map and mission (no budget), each with the
    context of its maps. The runner sizes its chunks itself (`mira.run.campaign`)."""
    factory = TaskFactory(manifest, measure_memory)
    ordered = sorted(runs, key=lambda r: (r.map_id, r.mission_id))
    tasks, start = [], 0
    for size in chunk_sizes(len(ordered), chunk_size):
        tasks.append(factory.task(ordered[start:start + size]))
        start += size
    return tasks
