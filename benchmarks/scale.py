"""Scale benchmark: planning time, success, path quality, per-map preparation and peak memory
of MIRA-PRM (default and anytime), PRM, PRM* and grid A* as public maps grow to 4096 per side.

Maps: the Moving AI city maps Berlin_1_256 and Paris_1_256 (256x256) and the 512x512 maps
room/8room_000, random/random512-10-0 and maze/maze512-4-0, each enlarged by
`np.kron(free, np.ones((f, f), bool))` for f in 1, 2, 4, 8, 16 (capped by `--max-side`,
default 4096; 8192 where memory allows with `--max-side 8192`), plus the ROS robot maps of
data/maps/ros/**/*.yaml (when that folder exists) at factor 1 (`--ros-sizes 1,2` adds 2).

Missions (the same cells at every factor, scaled as (row*f + f//2, col*f + f//2)): chains of 4
poses (3 legs) built from the map's own Moving AI scenario file `<name>.map.scen`: mission k
starts with the start and goal of one line of the two top buckets (lines spread evenly over
them), then adds, twice, the endpoint of a top-bucket line farthest from the previous pose
among those at least a quarter of the side from every pose so far (ties: first in file
order), all inside the largest 4-connected free component. Maps without
a scenario file (ROS) draw `generate_mission(grid, "distributed", 3, seed=k)` instead.

Each (map, factor) runs in a fresh subprocess of this script, so its peak RSS
(`ru_maxrss`) is that side's alone; the process calls `warm_up()` first (numba compile time
excluded) and reports its RSS before planning. Inside, planners are interleaved within each
(mission, seed), in an order rotated per run. Each run builds `planning_call(...)`, calls its
`prepare()` when it has one (per-map preparation, outside the timer), then times
`call(poses, rng, t0 + 60 s)`. The cold preparation is measured once per (side, planner):
`prepared.clear_cache()` then `call.prepare()`; the warm one by a second `call.prepare()`.
Validation (`validate_mission`) and the any-angle reference (`reference_legs`, once per
mission) run after all timed runs of the side, so the side's planning peak RSS excludes them.

    python benchmarks/scale.py [--quick] [--sizes 1,2,4] [--max-side 4096] [--maps city ...]
                               [--seeds 3] [--missions 3]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np
from _common import MOVINGAI_DIR, RESULTS_DIR, ROS_DIR, report

CITY = ("city/Berlin_1_256", "city/Paris_1_256")
LARGE = ("room/8room_000", "random/random512-10-0", "maze/maze512-4-0")
DEFAULT_MAPS = CITY + LARGE
DEFAULT_FACTORS = (1, 2, 4, 8, 16)
PLANNERS: tuple[tuple[str, str | None], ...] = (
    ("mira-prm", None), ("mira-prm", "anytime"), ("mira-prm", "paper"), ("prm", None),
    ("prm-star", None), ("astar", None))
MIRA = ("mira-prm", "mira-prm:anytime")
CEILING = 400
DEADLINE_S = 60.0
LEGS = 3
TOP_BUCKETS = 2
SPREAD = 0.25
"""A chained pose keeps at least SPREAD x the map's side from the mission's other poses."""
ROS_PATTERN = "distributed"
EST_BYTES_PER_CELL = 160
"""Rough upper estimate of a side's memory per cell; a side whose estimate exceeds the
machine's available memory is skipped ("where memory allows")."""
EST_BASE_BYTES = 400 * 2**20

# Goals of the issue (checked against this run's data below, never assumed).
GOAL_TIME_OVER_PRM = 1.5
GOAL_SIDES = (256, 4096)
GOAL_EXPONENT = 0.6
GOAL_PREP_SIDE = 4096
GOAL_PREP_COLD_S = 2.0
GOAL_PEAK_MB = 1024.0
GOAL_WARM_FRACTION = 0.1
"""'Warm skips it': a warm prepare() takes at most this fraction of the cold one."""


def label(alg: str, profile: str | None) -> str:
    """Planner label: the algorithm, with ':profile' for a non-default profile."""
    return alg if profile is None else f"{alg}:{profile}"


LABELS = tuple(label(a, p) for a, p in PLANNERS)


# ------------------------------------------------------------------------------ maps, missions


def available_maps() -> dict[str, dict]:
    """name -> {path, family, kind} for the default Moving AI maps and every ROS map."""
    maps = {}
    for name in DEFAULT_MAPS:
        path = MOVINGAI_DIR / f"{name}.map"
        if path.exists():
            maps[name] = {"path": str(path), "family": name.split("/")[0], "kind": "movingai"}
        else:
            print(f"scale: {path} not found, skipped", file=sys.stderr)
    if ROS_DIR.is_dir():
        for path in sorted(ROS_DIR.glob("**/*.yaml")) + sorted(ROS_DIR.glob("**/*.yml")):
            name = "ros/" + path.relative_to(ROS_DIR).with_suffix("").as_posix()
            maps[name] = {"path": str(path), "family": "ros", "kind": "ros"}
    return maps


def select(maps: dict[str, dict], selectors: list[str] | None) -> dict[str, dict]:
    """Maps named by a selector: the full name, its last part, or a folder prefix ('city')."""
    if not selectors:
        return maps
    out = {}
    for sel in selectors:
        sel = sel.strip().strip("/")
        hits = [n for n in maps if n == sel or n.split("/")[-1] == sel or n.startswith(sel + "/")]
        if not hits:
            raise SystemExit(f"scale: no map matches {sel!r} (maps: {', '.join(maps)})")
        out.update({n: maps[n] for n in hits})
    return out


def read_scen(path: Path) -> list[tuple[int, int, int, int, int, float, int, int]]:
    """Moving AI scenario lines: (bucket, start_row, start_col, goal_row, goal_col, optimal,
    width, height); the header line 'version 1' is skipped."""
    out = []
    for line in path.read_text().splitlines():
        parts = line.rstrip("\n").split("\t")
        if len(parts) < 9 or line.lower().startswith("version"):
            continue
        bucket, _, w, h, sx, sy, gx, gy, opt = parts[:9]
        out.append((int(bucket), int(sy), int(sx), int(gy), int(gx), float(opt), int(w), int(h)))
    return out


def scen_missions(grid, scen: Path, n: int) -> list[np.ndarray]:
    """`n` deterministic 4-pose chains from the top buckets of the scenario file (module doc)."""
    lines = read_scen(scen)
    if not lines:
        raise ValueError(f"{scen}: no scenario lines")
    w, h = lines[0][6], lines[0][7]
    if (h, w) != grid.shape:
        raise ValueError(f"{scen}: scenario size {h}x{w} differs from the map's {grid.shape}")
    top_buckets = sorted({ln[0] for ln in lines})[-TOP_BUCKETS:]
    main = grid.largest_component_mask()
    top = [ln for ln in lines if ln[0] in top_buckets
           and main[ln[1], ln[2]] and main[ln[3], ln[4]]]
    top.sort(key=lambda ln: -ln[0])  # stable: top bucket first, then file order
    ends = []
    for ln in top:
        for cell in ((ln[1], ln[2]), (ln[3], ln[4])):
            if cell not in ends:
                ends.append(cell)
    cand = np.array(ends, dtype=np.int64)
    missions = []
    for k in range(n):
        ln = top[(k * len(top)) // n]
        poses = [(ln[1], ln[2]), (ln[3], ln[4])]
        while len(poses) < LEGS + 1:
            p = np.array(poses, dtype=np.float64)
            d2 = ((cand[:, None, :] - p[None, :, :]) ** 2).sum(axis=2)
            apart = d2.min(axis=1) >= (SPREAD * max(grid.shape)) ** 2
            score = np.where(apart, d2[:, -1], -1.0) if apart.any() else d2.min(axis=1)
            poses.append(tuple(int(v) for v in cand[int(np.argmax(score))]))
        missions.append(np.array(poses, dtype=np.int64))
    return missions


def base_missions(grid, spec: dict, n: int) -> tuple[list[np.ndarray], str]:
    """Missions on the factor-1 map and how they were made."""
    scen = Path(spec["path"] + ".scen")
    if spec["kind"] == "movingai" and scen.exists():
        return scen_missions(grid, scen, n), f"scenario {scen.name}"
    from mira.errors import MissionError
    from mira.grid.missions import generate_mission
    out = []
    for k in range(n):
        try:
            out.append(generate_mission(grid, ROS_PATTERN, LEGS, k).poses)
        except MissionError as exc:
            print(f"scale: {spec['name']} mission {k}: {exc}", file=sys.stderr)
    return out, f"generate_mission({ROS_PATTERN!r}, {LEGS}, seed=k)"


def enlarge(grid, f: int):
    """The grid with every cell blown up to an f x f block."""
    from mira.grid.occupancy import OccupancyGrid
    if f == 1:
        return grid
    free = np.kron(grid.free, np.ones((f, f), dtype=bool))
    res = None if grid.resolution is None else grid.resolution / f
    return OccupancyGrid(free, res, f"{grid.name}x{f}", dict(grid.meta, enlarged=f))


def scale_poses(poses: np.ndarray, f: int) -> np.ndarray:
    """Cell (r, c) of the factor-1 map -> the centre cell of its f x f block."""
    return np.asarray(poses, dtype=np.int64) * f + f // 2


# ------------------------------------------------------------------------------ worker (one side)


def rss_mb() -> float:
    """Current resident set size in MB (NaN where /proc is not available)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        return math.nan


def maxrss_mb() -> float:
    """Peak RSS of this process so far in MB (ru_maxrss is KB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _prep_api():
    """The per-map preparation cache's `clear_cache`, or None when it does not exist yet."""
    try:
        from mira.planners import prepared
    except ImportError:
        return None
    return getattr(prepared, "clear_cache", None)


def _prep_fields(ret) -> tuple[float, float]:
    """(cold_s, warm_s) from what prepare() returned: a PrepTiming-like object or a pair."""
    if hasattr(ret, "cold_s"):
        return float(ret.cold_s), float(getattr(ret, "warm_s", math.nan))
    try:
        cold, warm = ret
        return float(cold), float(warm)
    except (TypeError, ValueError):
        return math.nan, math.nan


def _timed_prepare(call) -> tuple[float, float, float]:
    """Wall seconds of call.prepare() and its reported (cold_s, warm_s)."""
    t0 = time.perf_counter()
    ret = call.prepare()
    wall = time.perf_counter() - t0
    return (wall, *_prep_fields(ret))


def worker(job: dict) -> dict:
    """Plan every mission x seed x planner on one map at one factor; validate afterwards."""
    from mira.evaluate.mission import planning_call
    from mira.evaluate.reference import reference_legs
    from mira.grid.map_files import load_grid
    from mira.validate.validator import validate_mission
    from mira.warmup import warm_up

    t_start = time.perf_counter()
    warm_up()
    warm_up_s = time.perf_counter() - t_start
    base = load_grid(job["path"])
    missions, how = base_missions(base, job, job["missions"])
    f = job["factor"]
    grid = enlarge(base, f)
    missions = [scale_poses(p, f) for p in missions]
    for p in missions:
        if not all(grid.free[r, c] for r, c in p):
            raise RuntimeError(f"{job['name']} x{f}: a mission pose is blocked")
    grid.digest()  # the map's identity, computed once outside every timer
    out = {"job": job, "shape": list(grid.shape), "cells": int(grid.height * grid.width),
           "free_cells": int(grid.free_count), "missions_from": how,
           "missions": [p.tolist() for p in missions], "warm_up_s": warm_up_s,
           "rss_before_planning_mb": rss_mb(), "maxrss_before_planning_mb": maxrss_mb()}

    # Cold and warm per-map preparation, once per planner at this side.
    clear_cache = _prep_api()
    prep = {}
    for alg, profile in PLANNERS:
        call = planning_call(grid, alg, profile=profile, node_ceiling=job["ceiling"])
        entry = {"api": hasattr(call, "prepare"), "cache_cleared": clear_cache is not None}
        if entry["api"]:
            if clear_cache is not None:
                clear_cache()
            entry["cold_wall_s"], entry["cold_reported_s"], _ = _timed_prepare(call)
            entry["warm_wall_s"], _, entry["warm_reported_s"] = _timed_prepare(call)
        prep[label(alg, profile)] = entry
    out["prep"] = prep

    runs, legs_of = [], []
    order = list(PLANNERS)
    i_run = 0
    for mi, poses in enumerate(missions):
        mission_id = f"{job['name']}:{mi}"
        for seed in range(job["seeds"]):
            k = i_run % len(order)
            i_run += 1
            for alg, profile in order[k:] + order[:k]:
                name = label(alg, profile)
                rec = {"mission": mi, "seed": seed, "planner": name}
                rng = np.random.default_rng(
                    [seed, zlib.crc32(name.encode()), zlib.crc32(mission_id.encode())])
                try:
                    call = planning_call(grid, alg, profile=profile,
                                         node_ceiling=job["ceiling"])
                    if hasattr(call, "prepare"):
                        (rec["prep_wall_s"], rec["prep_cold_s"],
                         rec["prep_warm_s"]) = _timed_prepare(call)
                    t0 = time.perf_counter()
                    result = call(poses, rng, t0 + job["deadline_s"])
                    wall = time.perf_counter() - t0
                except Exception as exc:  # a crash is a failed run, not a failed benchmark
                    rec.update(wall_s=math.nan, success=False, error=repr(exc)[:300])
                    runs.append(rec)
                    legs_of.append(None)
                    continue
                nodes = int(result.counters.nodes_resident_max)
                rec.update(
                    wall_s=wall, success=bool(result.success), status=result.status,
                    failure_reason=result.failure_reason, nodes_resident_max=nodes,
                    within_ceiling=call.node_ceiling is None or nodes <= call.node_ceiling,
                    path_length=float(sum(lg.length for lg in result.legs if lg.success)))
                runs.append(rec)
                legs_of.append([lg.waypoints for lg in result.legs])
    out["peak_planning_mb"] = maxrss_mb()
    out["rss_after_planning_mb"] = rss_mb()

    # Untimed: the reference once per mission, then every run's validation.
    t_ref = time.perf_counter()
    refs = [float(sum(r.length for r in reference_legs(grid, p))) for p in missions]
    out["reference_s"] = time.perf_counter() - t_ref
    out["reference_lengths"] = refs
    for rec, legs in zip(runs, legs_of, strict=True):
        if legs is None:
            rec.update(valid=False, validated=False, path_ratio=math.nan)
            continue
        rep = validate_mission(grid, missions[rec["mission"]], legs)
        rec["valid"] = bool(rep.valid)
        rec["validated"] = bool(rec["success"] and rep.valid and rec["within_ceiling"]
                                and rec["wall_s"] <= job["deadline_s"])
        ref = refs[rec["mission"]]
        ok = rec["validated"] and math.isfinite(ref) and ref > 0
        rec["path_ratio"] = rec["path_length"] / ref if ok else math.nan
    out["runs"] = runs
    out["peak_total_mb"] = maxrss_mb()
    out["worker_s"] = time.perf_counter() - t_start
    return out


# ------------------------------------------------------------------------------ driver


def mem_available() -> float:
    """Bytes the kernel says are available (inf when unknown)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) * 1024
    except OSError:
        pass
    return math.inf


def run_side(job: dict) -> dict:
    """Run one (map, factor) in a fresh interpreter; its stderr passes through."""
    with tempfile.TemporaryDirectory(prefix="mira-scale-") as tmp:
        out = Path(tmp) / "side.json"
        proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker",
                               json.dumps(job), "--worker-out", str(out)], check=False)
        if proc.returncode != 0 or not out.exists():
            why = "killed (out of memory?)" if proc.returncode < 0 else "failed"
            return {"job": job, "error": f"worker {why}, exit code {proc.returncode}"}
        return json.loads(out.read_text())


def _median(xs) -> float:
    xs = [x for x in xs if math.isfinite(x)]
    return statistics.median(xs) if xs else math.nan


def _p95(xs) -> float:
    xs = [x for x in xs if math.isfinite(x)]
    return float(np.percentile(xs, 95)) if xs else math.nan


def fit_exponent(points: list[tuple[str, float, float]]) -> tuple[float, int]:
    """Slope of log(time) on log(cells) with one intercept per map (least squares), from
    (map, cells, median_s) points; maps with fewer than two sides add nothing."""
    groups: dict[str, list[tuple[float, float]]] = {}
    for m, cells, t in points:
        if math.isfinite(t) and t > 0:
            groups.setdefault(m, []).append((math.log(cells), math.log(t)))
    sxy = sxx = 0.0
    n = 0
    for pts in groups.values():
        if len({x for x, _ in pts}) < 2:
            continue
        xs, ys = np.array(pts).T
        dx, dy = xs - xs.mean(), ys - ys.mean()
        sxy += float((dx * dy).sum())
        sxx += float((dx * dx).sum())
        n += len(pts)
    return (sxy / sxx if sxx > 0 else math.nan), n


def analyse(sides: list[dict]) -> tuple[list[dict], list[dict], list[dict], dict]:
    """Run rows (map, side, planner), exponent rows, prep/memory rows and goal inputs."""
    rows, mem_rows = [], []
    for s in sides:
        if "error" in s:
            continue
        job, runs = s["job"], s["runs"]
        by = {p: [r for r in runs if r["planner"] == p] for p in LABELS}
        med = {p: _median([r["wall_s"] for r in by[p]]) for p in LABELS}
        star_ok = {(r["mission"], r["seed"]): r["path_ratio"] for r in by["prm-star"]
                   if r.get("validated")}
        shape = f"{s['shape'][0]}x{s['shape'][1]}"
        for p in LABELS:
            paired = [(r["path_ratio"], star_ok[(r["mission"], r["seed"])]) for r in by[p]
                      if r.get("validated") and (r["mission"], r["seed"]) in star_ok]
            rows.append({
                "map": job["name"], "side": max(s["shape"]), "shape": shape,
                "cells": s["cells"], "planner": p, "runs": len(by[p]),
                "median_ms": 1e3 * med[p], "p95_ms": 1e3 * _p95([r["wall_s"] for r in by[p]]),
                "validated": f"{sum(bool(r.get('validated')) for r in by[p])}/{len(by[p])}",
                "path_ratio": _median([a for a, _ in paired]),
                "prm_star_ratio_same": _median([b for _, b in paired]),
                "pairs": len(paired),
                "time_over_prm": med[p] / med["prm"] if med["prm"] > 0 else math.nan,
                "_ok": sum(bool(r.get("validated")) for r in by[p]),
                "_paired": paired,
            })
        mem = {"map": job["name"], "side": max(s["shape"]), "shape": shape,
               "rss_before_mb": s["rss_before_planning_mb"],
               "maxrss_before_mb": s["maxrss_before_planning_mb"],
               "peak_planning_mb": s["peak_planning_mb"], "peak_total_mb": s["peak_total_mb"]}
        for p in LABELS:
            e = s["prep"][p]
            mem[f"{p}_cold_ms"] = 1e3 * e.get("cold_wall_s", math.nan)
            mem[f"{p}_warm_ms"] = 1e3 * e.get("warm_wall_s", math.nan)
        mem["reference_s"] = s["reference_s"]
        mem["side_s"] = s["worker_s"]
        mem_rows.append(mem)
    exp_rows = []
    maps = list(dict.fromkeys(r["map"] for r in rows))
    for p in LABELS:
        pts = [(r["map"], r["cells"], r["median_ms"] / 1e3) for r in rows if r["planner"] == p]
        b, n = fit_exponent(pts)
        row = {"planner": p, "exponent_b": b, "points": n}
        for m in maps:
            row[m] = fit_exponent([q for q in pts if q[0] == m])[0]
        exp_rows.append(row)
    return rows, exp_rows, mem_rows, {"sides": sides}


def _status(ok: bool | None) -> str:
    return "n/a" if ok is None else ("MET" if ok else "NOT MET")


def goals(rows: list[dict], exp_rows: list[dict], mem_rows: list[dict],
          prep_api: bool) -> list[dict]:
    """Each goal of the issue with what this run measured and whether it is met."""
    out = []
    lo, hi = GOAL_SIDES
    in_range = [r for r in rows if lo <= r["side"] <= hi]
    for p in MIRA:
        rs = [r for r in in_range if r["planner"] == p and math.isfinite(r["time_over_prm"])]
        worst = max(rs, key=lambda r: r["time_over_prm"], default=None)
        sides = sorted({r["side"] for r in rs})
        out.append({
            "goal": f"{p} median time <= {GOAL_TIME_OVER_PRM}x PRM's at every side {lo}..{hi}",
            "measured": "no data" if worst is None else
            f"worst {worst['time_over_prm']:.2f}x ({worst['map']} {worst['shape']}); "
            f"sides {sides}",
            "status": _status(None if worst is None
                              else all(r["time_over_prm"] <= GOAL_TIME_OVER_PRM for r in rs))})
    for p in MIRA:
        e = next(r for r in exp_rows if r["planner"] == p)
        ok = None if not math.isfinite(e["exponent_b"]) else e["exponent_b"] <= GOAL_EXPONENT
        out.append({"goal": f"{p} exponent of median time vs cells <= {GOAL_EXPONENT}",
                    "measured": f"b = {e['exponent_b']:.3f} over {e['points']} (map, side) "
                                f"points, one intercept per map" if ok is not None
                    else "needs two or more sides of one map",
                    "status": _status(ok)})
    for p in MIRA:
        pairs = [(r, next(s for s in rows if s["planner"] == "prm-star" and s["map"] == r["map"]
                          and s["shape"] == r["shape"])) for r in rows if r["planner"] == p]
        bad = [f"{r['map']} {r['shape']} {r['_ok']}<{s['_ok']}" for r, s in pairs
               if r["_ok"] < s["_ok"]]
        out.append({"goal": f"{p} validated successes >= PRM*'s at each side",
                    "measured": f"{len(pairs) - len(bad)}/{len(pairs)} (map, side) met"
                                + (f"; short: {', '.join(bad)}" if bad else ""),
                    "status": _status(None if not pairs else not bad)})
    for p in MIRA:
        paired = [q for r in rows if r["planner"] == p for q in r["_paired"]]
        mine, star = _median([a for a, _ in paired]), _median([b for _, b in paired])
        out.append({"goal": f"{p} median path ratio <= PRM*'s (runs both validated)",
                    "measured": f"{mine:.4f} vs {star:.4f} on {len(paired)} paired runs",
                    "status": _status(None if not paired else mine <= star)})
    big = [m for m in mem_rows if m["side"] == GOAL_PREP_SIDE]
    size = f"{GOAL_PREP_SIDE}x{GOAL_PREP_SIDE}"
    why_na = (f"no {size} side in this run" if not big
              else "" if prep_api else "PlanningCall.prepare() absent: prep not measured")
    for p in MIRA:
        cold = [m[f"{p}_cold_ms"] / 1e3 for m in big]
        warm = [m[f"{p}_warm_ms"] / 1e3 for m in big]
        measurable = bool(big) and prep_api and all(map(math.isfinite, cold + warm))
        out.append({"goal": f"{p} per-map prep of a {size} map <= {GOAL_PREP_COLD_S} s cold",
                    "measured": f"worst cold {max(cold):.3f} s over {len(big)} map(s)"
                    if measurable else why_na,
                    "status": _status(max(cold) <= GOAL_PREP_COLD_S if measurable else None)})
        out.append({"goal": f"{p} warm prep skips the build ({size}: warm <= "
                            f"{GOAL_WARM_FRACTION:g} x cold)",
                    "measured": "warm/cold " + ", ".join(f"{w * 1e3:.1f}/{c * 1e3:.1f} ms"
                                                         for w, c in zip(warm, cold, strict=True))
                    if measurable else why_na,
                    "status": _status(all(w <= GOAL_WARM_FRACTION * c
                                          for w, c in zip(warm, cold, strict=True))
                                      if measurable else None)})
    peak = max((m["peak_planning_mb"] for m in big), default=math.nan)
    out.append({"goal": f"peak memory of a {size} side (prep and planning) < {GOAL_PEAK_MB:g} MB",
                "measured": f"worst {peak:.0f} MB (ru_maxrss, includes the ~RSS before "
                            f"planning)" if big else f"no {size} side in this run",
                "status": _status(peak < GOAL_PEAK_MB if big else None)})
    return out


def plot(rows: list[dict], path: Path) -> None:
    """Median time per run against cells, log-log: one bold line per planner (median over the
    maps' runs pooled at each cell count), thin lines per map in the same colour."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 5))
    for i, p in enumerate(LABELS):
        colour = f"C{i}"
        rs = [r for r in rows if r["planner"] == p and math.isfinite(r["median_ms"])]
        for m in dict.fromkeys(r["map"] for r in rs):
            pts = sorted((r["cells"], r["median_ms"]) for r in rs if r["map"] == m)
            ax.plot(*zip(*pts, strict=True), color=colour, alpha=0.25, lw=0.8)
        cells = sorted({r["cells"] for r in rs})
        pooled = [_median([r["median_ms"] for r in rs if r["cells"] == c]) for c in cells]
        ax.plot(cells, pooled, "o-", color=colour, lw=2, label=p)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("cells (H x W)")
    ax.set_ylabel("median time per run (ms)")
    ax.set_title(f"Planning time vs map size (ceiling {CEILING}; thin lines: single maps)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true",
                    help="one city map, factors 1,2, one mission, one seed (under a minute)")
    ap.add_argument("--sizes", default=None,
                    help="enlargement factors per side, comma-separated (default 1,2,4,8,16)")
    ap.add_argument("--max-side", type=int, default=4096,
                    help="largest side to run (default 4096; 8192 lets the 512 maps reach 8192)")
    ap.add_argument("--maps", nargs="+", default=None,
                    help="map names, last parts or folders (city, ros, maze/maze512-4-0 ...); "
                         "default: the five Moving AI maps and every ROS map")
    ap.add_argument("--ros-sizes", default="1", help="factors for the ROS maps (default 1)")
    ap.add_argument("--seeds", type=int, default=3, help="planner seeds 0..N-1 (default 3)")
    ap.add_argument("--missions", type=int, default=3, help="missions per map (default 3)")
    ap.add_argument("--ceiling", type=int, default=CEILING, help="node ceiling (default 400)")
    ap.add_argument("--deadline", type=float, default=DEADLINE_S, help="seconds per run")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("--worker-out", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.quick:
        args.maps = args.maps or [CITY[0]]
        args.sizes = args.sizes or "1,2"
        args.missions, args.seeds = 1, 1
    return args


def _ints(text: str) -> list[int]:
    vals = sorted({int(v) for v in text.split(",") if v.strip()})
    if not vals or min(vals) < 1:
        raise SystemExit(f"scale: factors must be positive integers, got {text!r}")
    return vals


def main(argv: list[str] | None = None) -> None:
    """Run every (map, factor) side in its own process, then print and save the tables."""
    args = parse_args(argv)
    if args.worker:
        result = worker(json.loads(args.worker))
        Path(args.worker_out).write_text(json.dumps(result))
        return
    from mira.grid.map_files import load_grid

    factors = _ints(args.sizes or ",".join(map(str, DEFAULT_FACTORS)))
    ros_factors = _ints(args.ros_sizes)
    maps = select(available_maps(), args.maps)
    if args.quick:
        maps = {n: s for n, s in maps.items() if s["kind"] == "movingai"} or maps
    suffix = "_quick" if args.quick else ""
    sides, skipped = [], []
    t0 = time.perf_counter()
    for name, spec in maps.items():
        shape = load_grid(spec["path"]).shape
        for f in ros_factors if spec["kind"] == "ros" else factors:
            side = max(shape) * f
            if side > args.max_side:
                continue
            need = EST_BASE_BYTES + EST_BYTES_PER_CELL * shape[0] * shape[1] * f * f
            if need > mem_available():
                skipped.append(f"{name} x{f} (needs ~{need / 2**30:.1f} GB)")
                continue
            job = {**spec, "name": name, "factor": f, "missions": args.missions,
                   "seeds": args.seeds, "ceiling": args.ceiling, "deadline_s": args.deadline}
            ts = time.perf_counter()
            s = run_side(job)
            sides.append(s)
            msg = s.get("error") or (f"peak {s['peak_planning_mb']:.0f} MB, "
                                     f"{len(s['runs'])} runs")
            print(f"scale: {name} x{f} ({side}): {time.perf_counter() - ts:.1f} s, {msg}",
                  file=sys.stderr, flush=True)
    failed = [f"{s['job']['name']} x{s['job']['factor']}: {s['error']}" for s in sides
              if "error" in s]
    if not any("error" not in s for s in sides):
        raise SystemExit("scale: no side ran" + (f" ({'; '.join(failed)})" if failed else ""))
    rows, exp_rows, mem_rows, _ = analyse(sides)
    prep_api = any(e["api"] for s in sides if "error" not in s for e in s["prep"].values())
    goal_rows = goals(rows, exp_rows, mem_rows, prep_api)

    run_rows = [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows]
    mission_note = "; ".join(sorted({f"{s['job']['name']}: {s['missions_from']}" for s in sides
                                     if "error" not in s}))
    report(f"scale_runs{suffix}", run_rows, notes=(
        f"{args.missions} mission(s) x {args.seeds} seed(s) per (map, side), 3 legs each, "
        f"ceiling {args.ceiling}, deadline {args.deadline:g} s; time = the timed planning call "
        f"only (prep outside); path_ratio = median delivered / any-angle reference length on "
        f"runs both this planner and prm-star validated (prm_star_ratio_same: PRM*'s on the "
        f"same runs); time_over_prm = median time / PRM's at the same map and side. "
        f"Missions: {mission_note}."))
    report(f"scale_exponents{suffix}", exp_rows, notes=(
        "exponent_b: least-squares slope of log(median time) on log(cells) over the sides, "
        "one intercept per map (maps with one side add nothing); per-map columns: that "
        "map's own slope"))
    report(f"scale_prep_memory{suffix}", mem_rows, notes=(
        "prep: wall time of PlanningCall.prepare() after prepared.clear_cache() (cold) and "
        "again (warm), per planner; NaN = no prepare() yet. Memory: each side in a fresh "
        "process; rss_before_mb = RSS after warm_up, map and missions, before any prep or "
        "planning (maxrss_before_mb: the peak so far, numba's compile included); "
        "peak_planning_mb = ru_maxrss after all prep and timed runs; "
        "peak_total_mb adds validation and the reference (untimed)."
        + (f" Skipped (memory): {', '.join(skipped)}." if skipped else "")
        + (f" Failed: {'; '.join(failed)}." if failed else "")))
    report(f"scale_goals{suffix}", goal_rows, notes=(
        "Goals of the issue, each checked against this run's data: MIRA-PRM default and "
        "anytime <= 1.5x PRM's planning time at every side 256..4096; exponent of MIRA-PRM's "
        "time vs cells <= 0.6; MIRA-PRM success >= PRM*'s at each side; MIRA-PRM median path "
        "ratio <= PRM*'s; per-map prep of a 4096x4096 map <= 2 s cold, peak memory < 1 GB, "
        "warm skips it. n/a = this run has no data for it (a goal at 4096 needs a 4096 side)."
        ))
    png = RESULTS_DIR / f"scale_time_vs_cells{suffix}.png"
    plot(rows, png)
    raw = RESULTS_DIR / f"scale_raw{suffix}.json"
    raw.write_text(json.dumps({"args": {k: v for k, v in vars(args).items()
                                        if not k.startswith("worker")},
                               "sides": sides, "skipped": skipped}, default=str) + "\n")
    print(f"\nplot: {png}; per-run records: {raw}; {time.perf_counter() - t0:.0f} s in all")


if __name__ == "__main__":
    main()
