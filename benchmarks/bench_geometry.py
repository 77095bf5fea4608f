"""Batched segment checks vs a plain per-segment Python loop over the same supercover walk.

10,000 random segments between free cells of a 96x128 `rooms` map, both run in this process.
"""

from __future__ import annotations

import numpy as np
from _common import best_of, report

from mira.grid.families import generate_map
from mira.planners.geometry.collision import segment_free, segments_free
from mira.warmup import warm_up


def main() -> None:
    """Measure throughput of both and print the ratio."""
    warm_up()
    grid = generate_map("rooms", seed=0).grid
    free_cells = np.argwhere(grid.free)
    rng = np.random.default_rng(0)
    n = 10_000
    a = free_cells[rng.integers(0, len(free_cells), n)]
    b = free_cells[rng.integers(0, len(free_cells), n)]
    segs = np.ascontiguousarray(np.hstack([a, b]).astype(np.int64))
    free = grid.free
    py_walk = segment_free.py_func  # the same walk, interpreted: a plain Python loop

    def python_loop():
        return [py_walk(free, int(s[0]), int(s[1]), int(s[2]), int(s[3])) for s in segs]

    batched = segments_free(free, segs)
    assert batched.tolist() == python_loop(), "batched and per-segment answers differ"
    t_py = best_of(python_loop, repeat=3)
    t_batch = best_of(lambda: segments_free(free, segs), repeat=20)
    report(
        "geometry_batched_segments",
        [
            {"method": "python loop (per segment)", "segments": n, "seconds": t_py,
             "segments_per_s": n / t_py, "ratio_vs_loop": 1.0},
            {"method": "segments_free (batched, numba)", "segments": n, "seconds": t_batch,
             "segments_per_s": n / t_batch, "ratio_vs_loop": t_py / t_batch},
        ],
        notes=f"free fraction of segments: {batched.mean():.3f}; goal: ratio >= 20x",
    )


if __name__ == "__main__":
    main()
