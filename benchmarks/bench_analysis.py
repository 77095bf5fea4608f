"""`mira analyze exp9`: wall time on the Exp.9 records, and the vectorised map-cluster bootstrap
against a plain Python loop over resamples on the same data and the same draws."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from _common import report

from mira.analysis import inference
from mira.pipeline import analyze_experiment


def main() -> None:
    """Needs results/exp9 (run `make run` first)."""
    if not Path("results/exp9/records").exists():
        print("bench_analysis: no results/exp9/records; run `make run` first (skipped)")
        return
    t0 = time.perf_counter()
    analyze_experiment("exp9")
    wall = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    maps = np.repeat(np.arange(12), 4)
    families = np.repeat(np.array(["maze", "rooms", "random"]), 16)
    values = rng.random(48)
    t0 = time.perf_counter()
    fast = inference.cluster_bootstrap(values, maps, families, n_resamples=20_000, rng=0)
    t_fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    slow = inference.cluster_bootstrap_slow(values, maps, families, n_resamples=20_000, rng=0)
    t_slow = time.perf_counter() - t0
    report("analysis_exp9", [
        {"measure": "mira analyze exp9 (20,000 resamples, all tables and figures)",
         "seconds": wall, "ratio": 1.0},
        {"measure": "cluster bootstrap, vectorised (12 maps x 4 missions, 20,000)",
         "seconds": t_fast, "ratio": t_slow / t_fast},
        {"measure": "cluster bootstrap, Python loop over resamples (same draws)",
         "seconds": t_slow, "ratio": 1.0},
    ], notes=f"same CI from both: {fast.low:.6f}..{fast.high:.6f} vs "
             f"{slow.low:.6f}..{slow.high:.6f}; goal: ratio >= 50x")


if __name__ == "__main__":
    main()
