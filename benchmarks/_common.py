"""Shared helpers for the benchmark scripts: timing and a plain results table."""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

RESULTS_DIR = Path(os.environ.get("MIRA_BENCH_DIR", "results/bench"))
DATA = Path(__file__).resolve().parents[1] / "data"
"""The project's own data folder (public maps with their sources and checksums)."""
MOVINGAI_DIR = DATA / "maps" / "movingai"
ROS_DIR = DATA / "maps" / "ros"


def best_of(fn: Callable[[], object], repeat: int = 5) -> float:
    """Minimum wall time of `repeat` calls (seconds): the least-disturbed measurement."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def report(name: str, rows: list[dict], notes: str = "") -> None:
    """Print a markdown table and save it with machine facts as JSON."""
    keys = list(rows[0])
    print(f"\n## {name}\n")
    print("| " + " | ".join(keys) + " |")
    print("|" + "---|" * len(keys))
    for row in rows:
        cells = [f"{v:.4g}" if isinstance(v, float) else str(v) for v in row.values()]
        print("| " + " | ".join(cells) + " |")
    if notes:
        print(f"\n{notes}")
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    doc = {
        "benchmark": name,
        "rows": rows,
        "notes": notes,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
    }
    (RESULTS_DIR / f"{name}.json").write_text(json.dumps(doc, indent=2) + "\n")
