"""One run key: its inputs from the manifest, `run_one` (the timed evaluation and its record),
`failed_record` (the `error` record of a run that could not finish), memory and machine load.

Timing: each process runs one key at a time (a process-wide lock, so dask worker threads
cannot overlap), after `warm_up()`. A `CallProbe` wraps the one timed planning call, outside
its timer (entered before the clock starts, left after it stops), and measures:

* the machine load, always (schema.LOAD_FIELDS): the 1-minute load average before and after
  the call, the host's CPU count, and the share of the call the planning thread spent
  runnable but waiting for a CPU (/proc/thread-self/schedstat); tens of microseconds;
* with `measure_memory`, the memory growth `mem_growth_mb`: on Linux the process's peak RSS
  is reset (`5` into /proc/self/clear_refs) just before the call and VmHWM is read right
  after, so it is the worker's RSS growth during planning (NumPy and numba allocations
  included) at the cost of a few /proc reads. Where clear_refs cannot be written, a second,
  untimed planning pass of the key under `tracemalloc` is the fallback (planners are
  deterministic given the key's RNG). The method is in the record's diagnostics JSON as
  `peak_mem_method` (`rss-hwm` or `tracemalloc`; absent when memory was not measured).

Growth is not the run's own peak: memory the worker freed earlier and the allocator reuses
does not grow the RSS (682 of Exp.9's 864 records show 0). A true per-run peak was not had
cheaply (measured on Exp.9, issue 23): trimming the heap (`malloc_trim(0)`) before each call
makes the growth nonzero for every run but moves the page faults into the timed call (PRM's
wall time +7-9%); a second, untimed planning pass repeats what is ~85% of a run's time (under
`tracemalloc`, which also slows the planner's Python and does not see numba's allocations,
the campaign's runs took 2.8x); glibc's counters (mallinfo2) give bytes in use at instants,
not a peak. So every record also carries `held_bytes` (`held_bytes()`): the bytes of the
NumPy arrays the planner's result holds after the call (the delivered legs and the final
roadmap the planner returns; per-map preparation left out), beside the roadmap's node and
edge counters (nodes_resident_max, edges).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import os
import threading
import time
import tracemalloc
from collections.abc import Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from mira.campaign.spec import SEQUENCE_MISSION, SEQUENCE_PATROL, Protocol, RunSpec
from mira.errors import InputError
from mira.evaluate.mission import evaluate_mission, planning_call
from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import MapUpdate
from mira.planners.prepared import shared_across_runs
from mira.planners.registry import activate_plugin, bound_ceiling
from mira.records.build import error_record, record_from_evaluation, utc_now
from mira.records.schema import CPU_COUNT, CPU_WAIT, LOAD_AVG, RunInfo
from mira.util.provenance import provenance
from mira.warmup import warm_up

if TYPE_CHECKING:
    from mira.campaign.manifest import Manifest

_RUN_LOCK = threading.Lock()
CLEAR_REFS = "/proc/self/clear_refs"
PROC_STATUS = "/proc/self/status"
SCHEDSTAT = "/proc/thread-self/schedstat"
"""The calling thread's scheduler statistics: CPU time, run-queue wait (ns), timeslices."""
METHOD_RSS = "rss-hwm"
METHOD_TRACEMALLOC = "tracemalloc"
MEMORY_METHOD_KEY = "peak_mem_method"
"""Key of the memory method in a record's diagnostics JSON (set only when memory is measured)."""


def patrol_poses(poses: np.ndarray, epochs: int) -> np.ndarray:
    """The closed patrol over `poses`, `epochs` times: epochs x len(poses) legs (Exp.2)."""
    poses = np.asarray(poses, dtype=np.int64).reshape(-1, 2)
    return np.vstack([np.tile(poses, (int(epochs), 1)), poses[:1]])


def run_poses(mission_poses: np.ndarray, run: RunSpec) -> np.ndarray:
    """The pose sequence a run plans: the mission's legs once, or its closed patrol."""
    if run.sequence == SEQUENCE_MISSION:
        return np.asarray(mission_poses, dtype=np.int64).reshape(-1, 2)
    if run.sequence == SEQUENCE_PATROL:
        return patrol_poses(mission_poses, run.epochs)
    raise InputError(f"run {run.run_key}: unknown sequence '{run.sequence}' "
                     f"(choose from: {SEQUENCE_MISSION}, {SEQUENCE_PATROL})")


def run_updates(frozen_map: Any, run: RunSpec) -> list[MapUpdate]:
    """The run's closure event as a MapUpdate list (empty without a closure)."""
    if not run.closure:
        return []
    if run.closure not in frozen_map.closures:
        raise InputError(f"run {run.run_key}: closure '{run.closure}' is not defined on map "
                         f"'{run.map_id}' (has: {', '.join(sorted(frozen_map.closures))})")
    if run.closure_before_leg is None:
        raise InputError(f"run {run.run_key}: closure '{run.closure}' has no "
                         "closure_before_leg")
    cells = frozen_map.closures[run.closure]
    return [MapUpdate(int(run.closure_before_leg), cells, run.closure)]


def run_inputs(manifest: Any, run: RunSpec) -> tuple[Any, np.ndarray, list[MapUpdate]]:
    """(frozen map, poses, updates) of a run; InputError naming a missing map or mission."""
    if run.map_id not in manifest.maps:
        raise InputError(f"run {run.run_key}: map id '{run.map_id}' is not in the manifest")
    if run.mission_id not in manifest.missions:
        raise InputError(f"run {run.run_key}: mission id '{run.mission_id}' is not in the "
                         "manifest")
    fmap = manifest.maps[run.map_id]
    return fmap, run_poses(manifest.missions[run.mission_id].poses, run), run_updates(fmap, run)


def run_info(manifest: Any, run: RunSpec) -> RunInfo:
    """Manifest facts a record carries (whatever is available when the run is broken)."""
    fmap, mission = manifest.maps.get(run.map_id), manifest.missions.get(run.mission_id)
    n_legs = None
    if mission is not None:
        with contextlib.suppress(InputError, ValueError):
            n_legs = len(run_poses(mission.poses, run)) - 1
    return RunInfo(
        family=getattr(fmap, "family", None),
        pattern=getattr(mission, "pattern", None),
        n_targets=None if mission is None else int(mission.n_targets),
        n_legs=n_legs,
        bucket=getattr(mission, "bucket", None),
        optimum=getattr(mission, "optimum", None),
    )


def check_plugins(runs: Sequence[RunSpec], plugin_dir: str | os.PathLike) -> None:
    """Load every plug-in `runs` name, from `plugin_dir`: InputError before anything runs when
    one is missing or its code changed since the manifest was frozen."""
    for name, token in sorted({(r.algorithm, r.plugin) for r in runs if r.plugin}):
        activate_plugin(name, token, plugin_dir)


def recorded_ceiling(run: RunSpec) -> int | None:
    """The ceiling a record carries: None for ceiling-exempt planners (registry.bound_ceiling)."""
    return bound_ceiling(run.algorithm, run.node_ceiling)


@contextlib.contextmanager
def traced_peak() -> Iterator[list[int]]:
    """Trace allocations in the block; the yielded list holds its peak bytes afterwards."""
    was_tracing = tracemalloc.is_tracing()
    if not was_tracing:
        tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    tracemalloc.reset_peak()
    out = [0]
    try:
        yield out
    finally:
        out[0] = max(0, tracemalloc.get_traced_memory()[1] - base)
        if not was_tracing:
            tracemalloc.stop()


def peak_planning_mb(grid: OccupancyGrid, poses: np.ndarray, run: RunSpec, deadline_s: float,
                     updates: Sequence[MapUpdate]) -> float:
    """Peak Python/NumPy memory (MiB) of planning the run once more, untimed, under tracing."""
    call = planning_call(grid, run.algorithm, profile=run.profile,
                         overrides=run.overrides_dict(), node_ceiling=run.node_ceiling,
                         updates=updates)
    rng = run.rng()
    with traced_peak() as peak:
        call(poses, rng, time.perf_counter() + deadline_s)
    return peak[0] / 2**20


def _message(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def failed_record(manifest: Any, run: RunSpec, reason: str, provenance_fields: dict | None = None
                  ) -> dict:
    """The `error` record of a run that could not finish (`reason` is its failure_reason):
    a planner exception, or a worker process that died while running it (the record is then
    made by the runner, with the runner's provenance and no worker pid)."""
    proto: Protocol = manifest.protocol
    if provenance_fields is None:
        provenance_fields = provenance()
        provenance_fields.update(started_at=utc_now(), worker_pid=None)
    return error_record(run, run_info(manifest, run), reason,
                        node_ceiling=recorded_ceiling(run), deadline_s=proto.deadline_s,
                        par_factor=proto.par_factor, provenance=provenance_fields)


def _status_kb(name: str) -> int:
    """A `VmXXX:  N kB` field of /proc/self/status, in KiB (one read of the file)."""
    fd = os.open(PROC_STATUS, os.O_RDONLY)
    try:
        data = os.read(fd, 1 << 16)
    finally:
        os.close(fd)
    at = data.find(name.encode("ascii") + b":")
    if at < 0:
        raise KeyError(name)
    return int(data[at + len(name) + 1:data.index(b"\n", at)].split()[0])


def reset_peak_rss() -> int | None:
    """Reset the process's peak RSS to its current RSS and return that RSS (KiB); None where
    /proc/self/clear_refs is absent or not writable (then measure with `tracemalloc`)."""
    try:
        fd = os.open(CLEAR_REFS, os.O_WRONLY)
        try:
            os.write(fd, b"5")
        finally:
            os.close(fd)
        return _status_kb("VmRSS")
    except (OSError, KeyError, ValueError, IndexError):
        return None


def rss_growth_mb(rss_before_kb: int) -> float | None:
    """Peak RSS since `reset_peak_rss` minus the RSS it returned, in MiB (None if unreadable)."""
    try:
        return max(0, _status_kb("VmHWM") - rss_before_kb) / 1024
    except (OSError, KeyError, ValueError, IndexError):
        return None


class RssProbe:
    """Context manager around the timed planning call (entered before its clock starts, left
    after it stops): `mb` is the call's RSS growth in MiB, None where the probe is unavailable."""

    def __init__(self) -> None:
        self.mb: float | None = None
        self._before: int | None = None

    def __enter__(self) -> RssProbe:
        self._before = reset_peak_rss()
        return self

    def __exit__(self, *exc: object) -> None:
        self.mb = None if self._before is None else rss_growth_mb(self._before)


def load_average() -> float | None:
    """The host's 1-minute load average; None where the platform has none."""
    try:
        return float(os.getloadavg()[0])
    except (OSError, AttributeError):
        return None


def run_queue_ns() -> int | None:
    """Nanoseconds the calling thread has spent runnable but waiting for a CPU (the second
    field of /proc/thread-self/schedstat); None where it cannot be read."""
    try:
        fd = os.open(SCHEDSTAT, os.O_RDONLY)
        try:
            return int(os.read(fd, 128).split()[1])
        finally:
            os.close(fd)
    except (OSError, ValueError, IndexError):
        return None


class CallProbe:
    """Context manager around the timed planning call (entered before its clock starts, left
    after it stops): `load` holds the record's machine-load columns (schema.LOAD_FIELDS), and
    with `memory` `mb` the call's memory growth (MiB, RSS; None where the probe is
    unavailable: then `run_one` falls back to `tracemalloc`). The run-queue reads sit
    innermost, so their window is the call's."""

    def __init__(self, memory: bool = False) -> None:
        self.rss = RssProbe() if memory else None
        self.load: dict[str, float | int | None] = {}
        self._load0: float | None = None
        self._wait0: int | None = None
        self._t0 = 0.0

    @property
    def mb(self) -> float | None:
        """The call's RSS growth (MiB); None without memory or where it is unavailable."""
        return None if self.rss is None else self.rss.mb

    def __enter__(self) -> CallProbe:
        self._load0 = load_average()
        if self.rss is not None:
            self.rss.__enter__()
        self._wait0 = run_queue_ns()
        self._t0 = time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        elapsed = time.perf_counter() - self._t0
        wait1 = run_queue_ns()
        if self.rss is not None:
            self.rss.__exit__(*exc)
        loads = [x for x in (self._load0, load_average()) if x is not None]
        share = None
        if self._wait0 is not None and wait1 is not None and elapsed > 0:
            share = min(1.0, max(0.0, (wait1 - self._wait0) * 1e-9 / elapsed))
        self.load = {LOAD_AVG: max(loads) if loads else None, CPU_COUNT: cpu_count(),
                     CPU_WAIT: share}


@functools.cache
def cpu_count() -> int | None:
    """The host's CPUs (os.cpu_count, read once: it reads a file each call)."""
    return os.cpu_count()


# ------------------------------------------------------------------------------- held bytes

_SKIP, _ARRAY, _MAPPING, _ITEMS, _OBJECT = range(5)
_KINDS: dict[type, tuple[int, tuple[str, ...]]] = {}
"""type -> (how the walk treats its instances, the slot names it follows), decided once."""


def _kind(cls: type) -> tuple[int, tuple[str, ...]]:
    """How `array_buffers` walks an instance of `cls`: arrays are counted; dicts, lists,
    tuples and sets, dataclasses and MIRA's own classes are followed (their values, fields,
    attributes and slots); nothing else is (no callables, modules, classes or foreign
    objects; no map: the OccupancyGrid is the run's input, not its own)."""
    kind = _KINDS.get(cls)
    if kind is None:
        slots: tuple[str, ...] = ()
        if issubclass(cls, np.ndarray):
            how = _ARRAY
        elif issubclass(cls, dict):
            how = _MAPPING
        elif issubclass(cls, list | tuple | set | frozenset):
            how = _ITEMS
        elif issubclass(cls, type | OccupancyGrid):
            how = _SKIP
        elif dataclasses.is_dataclass(cls) or cls.__module__.startswith("mira."):
            how = _OBJECT
            slots = tuple(n for c in cls.__mro__ for n in getattr(c, "__slots__", ())
                          if isinstance(n, str) and n not in ("__dict__", "__weakref__"))
        else:
            how = _SKIP
        kind = _KINDS[cls] = (how, slots)
    return kind


def _owner(arr: np.ndarray) -> np.ndarray:
    """The array that owns `arr`'s buffer: its outermost NumPy base (itself when it owns it,
    or when its memory belongs to a non-NumPy object such as a numba allocation)."""
    while isinstance(arr.base, np.ndarray):
        arr = arr.base
    return arr


def array_buffers(root: object, skip: frozenset[int] = frozenset()) -> dict[int, int]:
    """id -> nbytes of each distinct owning buffer among the NumPy arrays reachable from
    `root` (see `_kind`), leaving out the owners whose id is in `skip`."""
    seen: set[int] = set()
    buffers: dict[int, int] = {}
    stack = [root]
    while stack:
        obj = stack.pop()
        how, slots = _kind(type(obj))
        if how == _SKIP or id(obj) in seen:
            continue
        seen.add(id(obj))
        if how == _ARRAY:
            owner = _owner(obj)
            if id(owner) not in skip:
                buffers[id(owner)] = int(owner.nbytes)
        elif how == _MAPPING:
            stack.extend(obj.values())
        elif how == _ITEMS:
            stack.extend(obj)
        elif how == _OBJECT:
            stack.extend(getattr(obj, "__dict__", {}).values())
            stack.extend(getattr(obj, n) for n in slots if hasattr(obj, n))
    return buffers


_entry_owners: dict[int, tuple[object, frozenset[int]]] = {}
"""id(cached value) -> (the value, kept so its id stays its own; the ids of its buffers)."""
_shared_memo: tuple[tuple, frozenset[int]] = ((), frozenset())


def shared_buffers() -> frozenset[int]:
    """ids of the buffers the process shares across runs: the per-map preparation cache and
    the grid pools' spare arrays (`mira.planners.prepared`; reported as preparation). A
    cache entry is walked once, when first seen (entries do not change once built)."""
    global _shared_memo
    values, spares = shared_across_runs()
    key = (tuple(map(id, values)), tuple(map(id, spares)))
    if key == _shared_memo[0]:
        return _shared_memo[1]
    for value in values:
        if id(value) not in _entry_owners:
            _entry_owners[id(value)] = (value, frozenset(array_buffers(value)))
    live = set(key[0])
    for gone in [k for k in _entry_owners if k not in live]:  # evicted: forget them
        del _entry_owners[gone]
    ids = {i for k in key[0] for i in _entry_owners[k][1]}
    ids.update(id(_owner(a)) for a in spares)
    _shared_memo = (key, frozenset(ids))
    return _shared_memo[1]


def held_bytes(result: object) -> int:
    """Bytes of the NumPy arrays a planner's result holds (schema `held_bytes`): each owning
    buffer once, the process's shared per-map structures left out."""
    return sum(array_buffers(result, shared_buffers()).values())


def campaign_planners(manifest: Any) -> frozenset:
    """The registered (algorithm, profile) pairs a manifest runs (plug-ins aside)."""
    return frozenset((r.algorithm, r.profile) for r in getattr(manifest, "runs", ())
                     if not r.plugin)


def manifest_planners(manifest: Any) -> frozenset | None:
    """What a worker warms up before timing: the campaign's (algorithm, profile) pairs (a
    task's context carries them; a full manifest has its runs), None (everything) when
    neither is known."""
    return getattr(manifest, "planners", None) or campaign_planners(manifest) or None


def run_one(manifest: Manifest, run: RunSpec, measure_memory: bool = False) -> dict:
    """Evaluate one run key and return its record; an exception becomes an `error` record.

    Every record gets the machine load around the timed call and `held_bytes`; with
    `measure_memory`, `mem_growth_mb` is the RSS growth of the timed planning call
    (`rss-hwm`), or where that probe is unavailable the peak of an untimed `tracemalloc`
    pass."""
    with _RUN_LOCK:
        warm_up(manifest_planners(manifest))
        prov = provenance()
        prov["started_at"] = utc_now()
        proto: Protocol = manifest.protocol
        info = run_info(manifest, run)
        try:
            if run.plugin:
                activate_plugin(run.algorithm, run.plugin, getattr(manifest, "plugin_dir", None)
                                or ".")
            fmap, poses, updates = run_inputs(manifest, run)
            poses = np.asarray(poses, dtype=np.int64).reshape(-1, 2)
            probe = CallProbe(measure_memory)
            evaluation = evaluate_mission(
                fmap.grid, poses, run.algorithm, run.rng(), seed=run.seed,
                node_ceiling=run.node_ceiling, deadline_s=proto.deadline_s,
                par_factor=proto.par_factor, profile=run.profile,
                overrides=run.overrides_dict(), updates=updates, probe=probe)
            growth = probe.mb
        except Exception as exc:  # noqa: BLE001 - a broken run must not end the campaign
            return failed_record(manifest, run, _message(exc), prov)
        held = None
        with contextlib.suppress(Exception):  # a plug-in's odd result must not fail the run
            held = held_bytes(evaluation.result)
        method = METHOD_RSS if growth is not None else None
        if measure_memory and growth is None:
            with contextlib.suppress(Exception):
                growth = peak_planning_mb(fmap.grid, poses, run, proto.deadline_s, updates)
                method = METHOD_TRACEMALLOC
        if method is not None:
            res = evaluation.result
            res.diagnostics = {**res.diagnostics, MEMORY_METHOD_KEY: method}
        return record_from_evaluation(run, info, evaluation,
                                      mem_growth_mb=growth, held_bytes=held,
                                      load=probe.load, provenance=prov)
