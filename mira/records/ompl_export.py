"""A campaign's records as OMPL benchmark logs: one log per mission, our planners as OMPL's.

Each mission (a map and its ordered poses) is one OMPL experiment and one log file,
`<mission_id>.log`; each planner configuration (condition, algorithm, profile, overrides,
plug-in) is one OMPL planner, with the same name in every log; each record is one run, its
measures the run properties of `RUN_PROPERTIES`. OMPL's `ompl_benchmark_statistics.py` loads
the logs into a Planner Arena database (docs/planner-arena.md has the mapping).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from mira.errors import InputError
from mira.records.ompl_log import (
    BOOLEAN,
    ENUM,
    INTEGER,
    REAL,
    TEXT,
    EnumType,
    LogExperiment,
    Parameter,
    PlannerBlock,
    Property,
    render_log,
)
from mira.records.schema import MEM_GROWTH
from mira.util.protocol import (
    DEFAULT_PROFILE,
    REASON_UNREACHABLE,
    STATUS_ERROR,
    STATUS_OK,
    STATUS_TIMEOUT,
)
from mira.util.provenance import package_version

if TYPE_CHECKING:
    import pyarrow as pa

    from mira.campaign.manifest import Manifest

LIBRARY = "MIRA"
"""The log's library name (its first line, `MIRA version X`; Planner Arena's version)."""
OUT_SUBDIR = "ompl"
"""The default output folder inside results/<exp>/."""

# OMPL's ompl::base::PlannerStatus::StatusType values (OMPL 2.0.1, PlannerStatus.h).
EXACT_SOLUTION, TIMEOUT, CRASH, ABORT, INFEASIBLE = 6, 4, 7, 8, 9
STATUS_ENUM = EnumType("status", (
    "Unknown status", "Invalid start", "Invalid goal", "Unrecognized goal type", "Timeout",
    "Approximate solution", "Exact solution", "Crash", "Abort", "Infeasible"))
"""OMPL's status enum, value for value; 8 and 9 are described by their enum names (OMPL's
`asString` prints "Unknown status" for both)."""


def ompl_status(status: str, failure_reason: str | None) -> int:
    """Our run status as OMPL's PlannerStatus value."""
    if status == STATUS_OK:
        return EXACT_SOLUTION
    if status == STATUS_TIMEOUT:
        return TIMEOUT
    if status == STATUS_ERROR:
        return CRASH
    return INFEASIBLE if failure_reason == REASON_UNREACHABLE else ABORT


def _solution_length(r: dict) -> float | None:
    return r["path_length"] if r["status"] == STATUS_OK else None


RUN_PROPERTIES: tuple[tuple[Property, Callable[[dict], object]], ...] = (
    (Property("collision checks", INTEGER), lambda r: r["collision_checks"]),
    (Property("failure reason", TEXT), lambda r: r["failure_reason"]),
    (Property("graph motions", INTEGER), lambda r: r["edges"]),
    (Property("graph states", INTEGER), lambda r: r["nodes_resident_max"]),
    (Property("legs completed", INTEGER), lambda r: r["legs_completed"]),
    (Property("min clearance", REAL), lambda r: r["min_clearance"]),
    (Property("nodes added", INTEGER), lambda r: r["nodes_added"]),
    (Property("nodes initial", INTEGER), lambda r: r["nodes_initial"]),
    (Property("par2", REAL), lambda r: r["par2_s"]),
    # the worker's memory growth during the timed call (mem_growth_mb, peak_mem_mb in older
    # records; not a per-run peak); the property keeps its name, so existing Planner Arena
    # databases and queries keep working
    (Property("peak memory", REAL), lambda r: r[MEM_GROWTH]),
    (Property("reference length", REAL), lambda r: r["reference_length"]),
    (Property("reference ratio", REAL), lambda r: r["ref_ratio"]),
    (Property("run key", TEXT), lambda r: r["run_key"]),
    (Property("search expansions", INTEGER), lambda r: r["search_expansions"]),
    (Property("seed", INTEGER), lambda r: r["seed"]),
    (Property("solution length", REAL), _solution_length),
    (Property("solved", BOOLEAN), lambda r: r["status"] == STATUS_OK),
    (Property("status", ENUM), lambda r: ompl_status(r["status"], r["failure_reason"])),
    (Property("time", REAL), lambda r: r["wall_time_s"]),
    (Property("validated", BOOLEAN), lambda r: r["validated"]),
)
"""Each run property (name, OMPL type) and the record value it takes, sorted by name as OMPL
sorts them."""

CONFIG_FIELDS = ("condition", "algorithm", "profile", "overrides", "plugin", "node_ceiling",
                 "sequence", "epochs", "closure", "closure_before_leg")
"""The run identity fields that make a planner configuration (all but map, mission, seed)."""
COLUMNS = ("run_key", "map_id", "mission_id", "family", "pattern", "n_targets", *CONFIG_FIELDS,
           "seed", "status", "failure_reason", "validated", "wall_time_s", "par2_s",
           "path_length", "reference_length", "ref_ratio", "legs_completed", "nodes_initial",
           "nodes_added", "nodes_resident_max", "edges", "collision_checks",
           "search_expansions", "min_clearance", MEM_GROWTH, "mira_version", "git_commit",
           "host", "started_at")
"""The record columns the export reads."""


@dataclass(frozen=True)
class OmplExport:
    """What an export wrote: the folder, one log per mission, the runs and planners in them."""

    out_dir: Path
    files: tuple[Path, ...]
    runs: int
    planners: tuple[str, ...]
    expected_runs: int
    """The manifest's run keys (an incomplete campaign exports what is recorded)."""
    others: tuple[Path, ...] = ()
    """`.log` files already in the folder that this export did not write (left untouched)."""


def _blank(value: object) -> object:
    return None if value == "" else value


def _config(r: dict) -> tuple:
    return tuple(_blank(r[f]) for f in CONFIG_FIELDS)


def _run_config(run: object) -> tuple:
    return tuple(_blank(getattr(run, f)) for f in CONFIG_FIELDS)


def planner_names(configs: Sequence[tuple]) -> dict[tuple, str]:
    """A readable, unique planner name per configuration: `algorithm (profile) {overrides}
    [condition]` (profile when not the default, overrides when any, condition when the
    configurations span several); `#2`, `#3` ... when two would still share a name."""
    conditions = {c[0] for c in configs}
    names: dict[tuple, str] = {}
    taken: dict[str, int] = {}
    for c in configs:
        cond, alg, profile, overrides = c[:4]
        name = str(alg)
        if profile and profile != DEFAULT_PROFILE:
            name += f" ({profile})"
        if overrides and overrides != "{}":
            name += f" {overrides}"
        if len(conditions) > 1:
            name += f" [{cond}]"
        taken[name] = taken.get(name, 0) + 1
        names[c] = name if taken[name] == 1 else f"{name} #{taken[name]}"
    return names


def _settings(config: tuple) -> tuple[tuple[str, str], ...]:
    values = dict(zip(CONFIG_FIELDS, config, strict=True))
    out = []
    for key in sorted(CONFIG_FIELDS):
        value = values[key]
        if value is None and key in ("plugin", "closure", "closure_before_leg"):
            continue
        out.append((key.replace("_", " "), "none" if value is None else str(value)))
    return tuple(out)


def _one(values: Sequence, sep: str, default: str) -> str:
    found = sorted({str(v) for v in values if v})
    return sep.join(found) if found else default


def _setup(manifest: Manifest, mission_id: str, rows: list[dict]) -> str:
    first = rows[0]
    lines = [f"MIRA campaign {manifest.experiment}: mission {mission_id} on map "
             f"{first['map_id']}"]
    fmap = manifest.maps.get(first["map_id"])
    if fmap is not None:
        lines.append(f"map: family {fmap.family}, {fmap.grid.height} x {fmap.grid.width} "
                     "cells (rows x columns)")
    mission = manifest.missions.get(mission_id)
    if mission is not None:
        poses = "; ".join(f"{int(r)},{int(c)}" for r, c in mission.poses)
        lines.append(f"mission: pattern {mission.pattern}, {mission.n_targets} targets, poses "
                     f"(row,col; q0 first, visited in order): {poses}")
    p = manifest.protocol
    lines += [f"protocol: deadline {p.deadline_s:g} s per mission (the time limit), PAR-2 "
              f"factor {p.par_factor:g}; no memory limit (0 MB)",
              "a run is one mission (all its legs) by one planner configuration and seed; its "
              "random generator is seeded from its run key and seed (run property seed); no "
              "experiment-wide seed (0 written)",
              "time = the planner's timed wall time for the mission (per-map preparation "
              "excluded); solved = the planner delivered every leg (status ok); validated = "
              "MIRA's independent validator accepted the delivered path",
              f"records: mira {_one([r['mira_version'] for r in rows], ', ', 'unknown')}, git "
              f"{_one([r['git_commit'] for r in rows], ', ', 'unknown')}"]
    return "\n".join(lines)


def _parameters(manifest: Manifest, rows: list[dict]) -> tuple[Parameter, ...]:
    first = rows[0]
    out = [Parameter("campaign", TEXT, manifest.experiment),
           Parameter("map", TEXT, first["map_id"]),
           Parameter("family", TEXT, first["family"]),
           Parameter("pattern", TEXT, first["pattern"]),
           Parameter("targets", INTEGER, first["n_targets"])]
    fmap = manifest.maps.get(first["map_id"])
    if fmap is not None:
        out += [Parameter("map height", INTEGER, fmap.grid.height),
                Parameter("map width", INTEGER, fmap.grid.width)]
    return tuple(out)


def _date(rows: list[dict]) -> str:
    starts = [r["started_at"] for r in rows if r["started_at"] is not None]
    return min(starts).strftime("%Y-%m-%d %H:%M:%S") if starts else "unknown"


def _experiment(manifest: Manifest, mission_id: str, rows: list[dict],
                names: dict[tuple, str], order: dict[tuple, int]) -> LogExperiment:
    by_config: dict[tuple, list[dict]] = defaultdict(list)
    for r in rows:
        by_config[_config(r)].append(r)
    planners = []
    for config in sorted(by_config, key=lambda c: order[c]):
        runs = sorted(by_config[config], key=lambda r: (r["seed"], r["run_key"]))
        planners.append(PlannerBlock(
            names[config], _settings(config),
            tuple(tuple(get(r) for _, get in RUN_PROPERTIES) for r in runs)))
    counts = {len(p.runs) for p in planners}
    return LogExperiment(
        name=f"{manifest.experiment}/{mission_id}", library=LIBRARY,
        version=_one([r["mira_version"] for r in rows], "+", package_version()),
        host=_one([r["host"] for r in rows], ",", "UNKNOWN"), date=_date(rows),
        setup=_setup(manifest, mission_id, rows), seed=0,
        time_limit_s=manifest.protocol.deadline_s, memory_limit_mb=0.0,
        total_time_s=sum(r["wall_time_s"] or 0.0 for r in rows),
        properties=tuple(p for p, _ in RUN_PROPERTIES), planners=tuple(planners),
        run_count=counts.pop() if len(counts) == 1 else None,
        parameters=_parameters(manifest, rows), enums=(STATUS_ENUM,))


def _file_name(mission_id: str) -> str:
    if (not mission_id or "/" in mission_id or "\\" in mission_id or mission_id.startswith(".")
            or any(ch.isspace() for ch in mission_id)):
        raise InputError(f"mission id {mission_id!r} cannot be used as a log file name")
    return f"{mission_id}.log"


def build_logs(table: pa.Table, manifest: Manifest) -> dict[str, LogExperiment]:
    """Every mission's log (file name -> experiment), from an experiment's records."""
    rows = table.select(list(COLUMNS)).to_pylist()  # a table with every record column works too
    keys = [r["run_key"] for r in rows]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise InputError(f"{manifest.experiment}: run key {dup} is recorded more than once; "
                         f"run `mira validate {manifest.experiment}`")
    configs = list(dict.fromkeys(_run_config(run) for run in manifest.runs))
    configs += sorted({_config(r) for r in rows} - set(configs), key=repr)
    names, order = planner_names(configs), {c: i for i, c in enumerate(configs)}
    missions: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        missions[r["mission_id"]].append(r)
    mission_order = {m: i for i, m in enumerate(manifest.missions)}
    out = {}
    for mission_id in sorted(missions, key=lambda m: (mission_order.get(m, len(mission_order)),
                                                       m)):
        if len({r["map_id"] for r in missions[mission_id]}) != 1:
            raise InputError(f"{manifest.experiment}: mission {mission_id} has records on "
                             "more than one map")
        out[_file_name(mission_id)] = _experiment(manifest, mission_id, missions[mission_id],
                                                  names, order)
    return out


def write_ompl_logs(table: pa.Table, manifest: Manifest, out_dir: Path) -> OmplExport:
    """Write one log per mission into `out_dir`, each atomically (temp file, then rename)."""
    from mira.util.atomic import write_text_atomic

    logs = build_logs(table, manifest)
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--out {out_dir}: is a file, not a folder")
    files = []
    for name, exp in logs.items():
        write_text_atomic(out_dir / name, render_log(exp))
        files.append(out_dir / name)
    others = tuple(sorted(p for p in out_dir.glob("*.log") if p.name not in logs))
    planners = tuple(dict.fromkeys(p.name for exp in logs.values() for p in exp.planners))
    return OmplExport(out_dir, tuple(files), table.num_rows, planners, len(manifest.runs),
                      others)


def export_ompl(experiment: str, manifests_dir: Path, results_dir: Path,
                out_dir: Path | None = None, experiments_dir: Path | None = None) -> OmplExport:
    """Export a frozen experiment's records as OMPL benchmark logs (default folder
    results/<exp>/ompl/). InputError for an unknown experiment or one without records."""
    from mira.campaign.manifest import MANIFEST_FILE, load_manifest
    from mira.records.parts import read_records, results_layout_problem
    from mira.records.schema import records_dir

    name = Path(experiment).stem
    directory = Path(manifests_dir) / name
    if not (directory / MANIFEST_FILE).is_file():
        defined = experiments_dir is not None and (Path(experiments_dir) / f"{name}.yaml"
                                                   ).is_file()
        if defined:
            raise InputError(f"no records for {name}: it is not frozen yet ({directory} has no "
                             f"{MANIFEST_FILE}); run `mira run {name}` first")
        raise InputError(f"experiment '{name}' not found: no frozen manifest in {directory}")
    manifest = load_manifest(directory)
    problem = results_layout_problem(Path(results_dir), manifest.experiment)
    if problem:
        raise InputError(problem)
    rdir = records_dir(Path(results_dir), manifest.experiment)
    table = read_records(rdir, COLUMNS)  # the exported columns; UnreadablePart names a bad part
    if table.num_rows == 0:
        raise InputError(f"no records for {manifest.experiment} in {rdir}: run "
                         f"`mira run {manifest.experiment}` first")
    out = Path(out_dir) if out_dir is not None else (
        Path(results_dir) / manifest.experiment / OUT_SUBDIR)
    return write_ompl_logs(table, manifest, out)
