"""Per-map preparation: what depends only on the map is built once, cached by the map's digest.

A planner names what it needs of a map (a clearance field, a free-cell index, a coarse
pyramid) through `prepared(grid, kind, params, build)`. The first call for a map builds it and
records how long that took (the map's *cold* preparation time); later calls in the process, for
any mission on a map with the same cells, return the cached structure (*warm*). The evaluation
calls a planner's `prepare_map(grid)` before its timer starts and reports both figures beside the
planning time (`prep_timing`); a planner called directly builds what it needs on first use,
inside its own timer.

`GridPool` lends grid-shaped scratch arrays in a known state (for example all -1) and takes them
back with only the cells a mission wrote reset, so per-mission work stays proportional to what
the mission touches, not to the map's area.
"""

from __future__ import annotations

import os
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Hashable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from mira.grid.occupancy import OccupancyGrid

T = TypeVar("T")

CACHE_BYTES = int(float(os.environ.get("MIRA_PREP_CACHE_MB", "3072")) * 2**20)
"""Upper bound on the bytes the cache keeps (least recently used maps are dropped first)."""


@dataclass
class _Entry:
    value: Any
    build_s: float
    nbytes: int


_lock = threading.RLock()
_cache: OrderedDict[tuple, _Entry] = OrderedDict()
_log = threading.local()


def _nbytes(value: object) -> int:
    """Bytes held by the arrays of a prepared structure (its `nbytes` attribute if it has one)."""
    size = getattr(value, "nbytes", None)
    if isinstance(size, int | np.integer):
        return int(size)
    if isinstance(value, np.ndarray):
        return int(value.nbytes)
    return 0


def prepared(grid: OccupancyGrid, kind: str, build: Callable[[OccupancyGrid], T],
             params: Hashable = ()) -> T:
    """The `kind` structure of `grid` (with `params`), built by `build(grid)` on a miss."""
    key = (kind, params, grid.shape, grid.digest())
    with _lock:
        entry = _cache.get(key)
        if entry is not None:
            _cache.move_to_end(key)
    if entry is None:
        t0 = time.perf_counter()
        value = build(grid)
        entry = _Entry(value, time.perf_counter() - t0, _nbytes(value))
        with _lock:
            _cache[key] = entry
            _evict()
    touched = getattr(_log, "entries", None)
    if touched is not None:
        touched[key] = entry
    return entry.value


def _evict() -> None:
    total = sum(e.nbytes for e in _cache.values())
    while total > CACHE_BYTES and len(_cache) > 1:
        _, old = _cache.popitem(last=False)
        total -= old.nbytes


def clear_cache() -> None:
    """Forget every prepared structure (the next use of any map is cold again)."""
    with _lock:
        _cache.clear()
        _pools.clear()


def cache_bytes() -> int:
    """Bytes held by the cache now."""
    with _lock:
        return sum(e.nbytes for e in _cache.values())


@dataclass(frozen=True)
class PrepTiming:
    """A run's per-map preparation: its cold build time and what this run spent obtaining it."""

    cold_s: float
    """Time to build the structures this planner needs of the map, from nothing (measured
    when they were built, by this run or an earlier one in the process)."""
    warm_s: float
    """Time this run spent obtaining them: the build when cold, a cache lookup when warm."""


@contextmanager
def _recording() -> Iterator[tuple[dict, dict]]:
    outer, outer_pools = getattr(_log, "entries", None), getattr(_log, "pools", None)
    _log.entries, _log.pools = {}, {}
    try:
        yield _log.entries, _log.pools
    finally:
        inner, inner_pools = _log.entries, _log.pools
        _log.entries, _log.pools = outer, outer_pools
        if outer is not None:
            outer.update(inner)
        if outer_pools is not None:
            outer_pools.update(inner_pools)


def prep_timing(planner: object, grid: OccupancyGrid) -> PrepTiming:
    """Run the planner's `prepare_map(grid)` (if it has one) and time it, cold and warm."""
    hook = getattr(planner, "prepare_map", None)
    if not callable(hook):
        return PrepTiming(0.0, 0.0)
    with _recording() as (entries, pools):
        t0 = time.perf_counter()
        hook(grid)
        warm = time.perf_counter() - t0
    cold = sum(e.build_s for e in entries.values()) + sum(p.alloc_s for p in pools.values())
    return PrepTiming(float(cold), warm)


class GridPool:
    """Grid-shaped scratch arrays lent in a known fill state and returned reset by the borrower.

    `borrow()` hands out an array whose every cell equals `fill`; the borrower must set the cells
    it wrote back to `fill` before `give_back()`. Arrays never given back are simply not reused.
    Thread-safe: two borrowers never share an array.
    """

    def __init__(self, shape: tuple[int, ...], dtype: type | np.dtype, fill: object) -> None:
        self.shape = tuple(shape)
        self.dtype = np.dtype(dtype)
        self.fill = fill
        self._free: list[np.ndarray] = []
        self._lock = threading.Lock()
        self.alloc_s = 0.0
        """Time `warm` took to allocate its array (0 until then)."""

    def borrow(self) -> np.ndarray:
        """An array of `shape` with every cell equal to `fill` (any content if fill is None)."""
        with self._lock:
            if self._free:
                return self._free.pop()
        if self.fill is None:
            return np.empty(self.shape, dtype=self.dtype)
        return np.full(self.shape, self.fill, dtype=self.dtype)  # written: no lazy pages

    def warm(self) -> None:
        """Allocate one array now (per-map preparation), so no timed run pays for it; the
        allocation time counts in the cold preparation figure of `prep_timing`."""
        touched = getattr(_log, "pools", None)
        if touched is not None:
            touched[id(self)] = self
        with self._lock:
            if self._free:
                return
        t0 = time.perf_counter()
        arr = self.borrow()
        if self.fill is None:
            arr.fill(0)  # touch every page
        self.give_back(arr)
        self.alloc_s = time.perf_counter() - t0

    def give_back(self, arr: np.ndarray) -> None:
        """Return an array whose cells are all `fill` again (keeps at most two spares)."""
        with self._lock:
            if len(self._free) < 2:
                self._free.append(arr)

    def is_clean(self) -> bool:
        """True when every spare array is back in its fill state (for tests)."""
        with self._lock:
            return self.fill is None or all(bool(np.all(a == self.fill)) for a in self._free)


_pools: dict[tuple, GridPool] = {}


def grid_pool(shape: tuple[int, ...], name: str, dtype: type | np.dtype,
              fill: object) -> GridPool:
    """The process's pool of `name` scratch arrays for maps of this shape."""
    key = (name, shape, dtype, fill)
    pool = _pools.get(key)  # dict reads are atomic; only creation takes the lock
    if pool is None:
        with _lock:
            pool = _pools.get(key)
            if pool is None:
                pool = _pools[key] = GridPool(shape, dtype, fill)
    return pool


def shared_across_runs() -> tuple[tuple[object, ...], tuple[np.ndarray, ...]]:
    """What this process keeps from one run to the next: the cached per-map values and the
    grid pools' spare arrays (a run's memory figures leave them out: they are preparation)."""
    values = tuple(entry.value for entry in list(_cache.values()))
    spares = tuple(a for pool in list(_pools.values()) for a in list(pool._free))
    return values, spares
