"""The `mira` command line: parses arguments and calls library functions; nothing more.

Bad input raises `mira.errors.InputError`; `main` turns it into one line on stderr and exit
code 2. Output files are written atomically, only after all the work succeeded.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Annotated

import typer

from mira.campaign.spec import DEADLINE_S
from mira.errors import InputError

app = typer.Typer(
    help="MIRA: ordered inspection-route planning and benchmarking on occupancy grids.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)
maps_app = typer.Typer(help="Generate, inspect and draw occupancy-grid maps.",
                       no_args_is_help=True)
missions_app = typer.Typer(help="Draw ordered inspection missions on a map.",
                           no_args_is_help=True)
def _version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        typer.echo(f"mira {version('mira')}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """MIRA: ordered inspection-route planning and benchmarking on occupancy grids."""


app.add_typer(maps_app, name="maps")
app.add_typer(missions_app, name="missions")

MapArg = Annotated[
    Path,
    typer.Argument(help="Map file: .npy, Moving AI .map, ROS .yaml (+ image), .png or .pgm.",
                   show_default=False),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print JSON instead of text.")]


def _require_suffix(path: Path | None, suffixes: tuple[str, ...], option: str) -> None:
    if path is not None and path.suffix.lower() not in suffixes:
        raise InputError(f"{option} {path}: expected a file ending in {' or '.join(suffixes)}")


_PAIR = re.compile(r"\[\s*(-?\d+),\s*(-?\d+)\s*\]")


def _print_json(doc: object) -> None:
    """Indented JSON with [row, col] pairs kept on one line."""
    text = json.dumps(doc, indent=2, allow_nan=False)
    typer.echo(_PAIR.sub(r"[\1, \2]", text))


def _parse_params(items: list[str]) -> dict[str, str]:
    params: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"--param '{item}': expected KEY=VALUE")
        params[key.strip()] = value.strip()
    return params


@maps_app.command("families")
def maps_families() -> None:
    """List the procedural map families and their parameters."""
    from mira.grid.families import family_help, family_names

    typer.echo("\n\n".join(family_help(name) for name in family_names()))


@maps_app.command("generate")
def maps_generate(
    family: Annotated[str, typer.Argument(help="Family name (see `mira maps families`).",
                                          show_default=False)],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output map: .npy or .map.",
                                      show_default=False)],
    seed: Annotated[int, typer.Option(help="Generator seed.")] = 0,
    height: Annotated[int, typer.Option(help="Rows.")] = 96,
    width: Annotated[int, typer.Option(help="Columns.")] = 128,
    param: Annotated[list[str], typer.Option(
        "--param", "-p", help="Override a family parameter, KEY=VALUE (repeatable).")] = [],  # noqa: B006
) -> None:
    """Generate a seeded map; closure events (gate-closure) go to <out>.closures.json."""
    from mira.grid.families import generate_map
    from mira.grid.io import closures_path, save_closures, save_grid

    _require_suffix(out, (".npy", ".map"), "--out")
    gm = generate_map(family, seed, height, width, **_parse_params(param))
    save_grid(gm.grid, out)
    msg = f"wrote {out} ({gm.grid.height}x{gm.grid.width}, {100 * gm.grid.free_fraction:.1f}% free)"
    if gm.closures:
        save_closures(gm.closures, out)
        msg += f" and {closures_path(out)} ({', '.join(sorted(gm.closures))})"
    typer.echo(msg)


@maps_app.command("info")
def maps_info(map_path: MapArg, as_json: JsonOpt = False) -> None:
    """Size, free fraction and 4-connected free components of a map."""
    from mira.grid.io import load_grid
    from mira.grid.summary import map_info

    info = map_info(load_grid(map_path))
    if as_json:
        _print_json(info.to_dict())
    else:
        typer.echo(info.to_text())


@maps_app.command("show")
def maps_show(
    map_path: MapArg,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output PNG.", show_default=False)],
    poses: Annotated[str | None, typer.Option(
        help='Ordered poses "r,c;r,c;...", drawn numbered in visit order.')] = None,
) -> None:
    """Draw a map (obstacles, closure cells if any, poses in visit order) as PNG."""
    from mira.grid.io import load_closures, load_grid
    from mira.grid.missions import parse_poses
    from mira.plotting import plot_map

    _require_suffix(out, (".png",), "--out")
    grid = load_grid(map_path)
    pose_arr = None
    if poses is not None:
        pose_arr = parse_poses(poses)
        _check_in_grid(grid, pose_arr)
    closures = load_closures(map_path, shape=grid.shape)
    plot_map(grid, out, poses=pose_arr, closures=closures)
    typer.echo(f"wrote {out}")


def _check_in_grid(grid, poses) -> None:
    for k, (r, c) in enumerate(poses):
        if not grid.in_bounds(int(r), int(c)):
            raise InputError(f"--poses: pose {k} at ({r},{c}) is outside the "
                             f"{grid.height}x{grid.width} grid")


@missions_app.command("generate")
def missions_generate(
    map_path: MapArg,
    pattern: Annotated[str, typer.Option(
        help="cross-zone, distributed, clustered, random or alternating.")] = "random",
    targets: Annotated[int, typer.Option(help="Number of inspection targets (legs).")] = 6,
    seed: Annotated[int, typer.Option(help="Mission seed.")] = 0,
    clearance: Annotated[float, typer.Option(help="Minimum pose clearance, cells.")] = 1.5,
    min_separation: Annotated[float, typer.Option(help="Minimum pose spacing, cells.")] = 6.0,
    as_json: JsonOpt = False,
) -> None:
    """Draw an ordered mission (deployment pose + targets) and print it as --poses text."""
    from mira.grid.families import closure_keep_out
    from mira.grid.io import load_closures, load_grid
    from mira.grid.missions import format_poses, generate_mission

    grid = load_grid(map_path)
    closures = load_closures(map_path, shape=grid.shape)
    keep_out = closure_keep_out(closures, grid.shape) if closures else None
    mission = generate_mission(grid, pattern, targets, seed, clearance=clearance,
                               min_separation=min_separation, keep_out=keep_out)
    if as_json:
        _print_json({"pattern": mission.pattern, "seed": mission.seed,
                     "poses": mission.poses.tolist()})
    else:
        typer.echo(format_poses(mission.poses))


ExpArg = Annotated[str, typer.Argument(
    help="Experiment name (exp1 ... exp9, smoke, ...) or a path to its YAML.",
    show_default=False)]
ExperimentsDirOpt = Annotated[Path, typer.Option(
    "--experiments-dir", help="Folder of experiment definitions.")]
ManifestsDirOpt = Annotated[Path, typer.Option(
    "--manifests-dir", help="Folder of frozen manifests.")]
ResultsDirOpt = Annotated[Path, typer.Option("--results-dir", help="Folder of run results.")]


@app.command("list")
def list_cmd(experiments_dir: ExperimentsDirOpt = Path("experiments")) -> None:
    """List the experiment definitions: run keys, records and the measured run time."""
    from mira.campaign.expand import list_experiments

    rows = list_experiments(experiments_dir)
    typer.echo(f"{'experiment':14s} {'run keys':>9s} {'records':>9s}  {'run time':14s}  title")
    for r in rows:
        typer.echo(f"{r.name:14s} {r.run_keys:9,d} {r.records:9,d}  {r.runtime or '-':14s}  "
                   f"{r.title}")


@app.command("freeze")
def freeze_cmd(experiment: ExpArg, experiments_dir: ExperimentsDirOpt = Path("experiments"),
               manifests_dir: ManifestsDirOpt = Path("manifests")) -> None:
    """Freeze an experiment: build its maps and missions and write a hashed manifest."""
    from mira.campaign.manifest import load_manifest
    from mira.workspace import freeze_experiment

    out = freeze_experiment(experiment, experiments_dir, manifests_dir)
    m = load_manifest(out)
    typer.echo(f"froze {m.experiment} into {out}/: {len(m.maps)} maps, {len(m.missions)} "
               f"missions, {len(m.runs):,d} run keys ({m.expected_records:,d} records)")


@app.command("validate")
def validate_cmd(experiment: ExpArg, experiments_dir: ExperimentsDirOpt = Path("experiments"),
                 manifests_dir: ManifestsDirOpt = Path("manifests"),
                 results_dir: ResultsDirOpt = Path("results")) -> None:
    """Check a frozen manifest (and its results, if any). Exit 0 clean, 1 problems found."""
    from mira.workspace import validate_experiment

    v = validate_experiment(experiment, experiments_dir, manifests_dir, results_dir)
    for msg in v.warnings:
        typer.echo(f"warning: {msg}")
    for msg in v.errors:
        typer.echo(f"problem: {msg}")
    scope = "manifest and results" if v.results_checked else "manifest (no results yet)"
    if v.errors:
        typer.echo(f"{len(v.errors)} problem(s) found in the {scope}")
        raise typer.Exit(1)
    typer.echo(f"clean: {scope}")


@app.command("run")
def run_cmd(
    experiment: ExpArg,
    jobs: Annotated[int, typer.Option("--jobs", "-j", help="Parallel workers.")] = 2,
    backend: Annotated[str, typer.Option(help="loky (this machine) or dask (a cluster).")
                       ] = "loky",
    address: Annotated[str | None, typer.Option(
        help="Dask scheduler address, e.g. tcp://HOST:8786 (with --backend dask).")] = None,
    limit: Annotated[int | None, typer.Option(help="Run at most N pending keys.")] = None,
    algorithms: Annotated[str | None, typer.Option(
        help="Only these algorithms, comma-separated.")] = None,
    retry_errors: Annotated[bool, typer.Option(
        "--retry-errors", help="Rerun the keys whose record has status error.")] = False,
    memory: Annotated[bool, typer.Option(
        "--memory/--no-memory", help="Measure peak memory in a separate untimed pass.")
    ] = True,
    experiments_dir: ExperimentsDirOpt = Path("experiments"),
    manifests_dir: ManifestsDirOpt = Path("manifests"),
    results_dir: ResultsDirOpt = Path("results"),
) -> None:
    """Run an experiment's keys in parallel (resumes: recorded keys are skipped)."""
    from mira.run.campaign import run_campaign
    from mira.workspace import ensure_manifest

    if jobs < 1:
        raise InputError(f"--jobs {jobs}: must be at least 1")
    if backend not in ("loky", "dask"):
        raise InputError(f"--backend {backend}: choose loky or dask")
    if backend == "dask" and not address:
        raise InputError("--backend dask needs --address tcp://HOST:PORT")
    if limit is not None and limit < 0:
        raise InputError(f"--limit {limit}: must not be negative")
    algs = [a.strip() for a in algorithms.split(",") if a.strip()] if algorithms else None
    if algs:
        from mira.planners.registry import get_spec

        for a in algs:
            get_spec(a)
    manifest = ensure_manifest(experiment, experiments_dir, manifests_dir)
    summary = run_campaign(manifest, results_dir, jobs=jobs, backend=backend, address=address,
                           limit=limit, algorithms=algs, retry_errors=retry_errors,
                           progress=True, measure_memory=memory)
    typer.echo(f"{manifest.experiment}: {summary.ran} runs done, {summary.skipped_done} already "
               f"recorded, {summary.errors} errors, {summary.wall_s:.1f} s -> "
               f"{summary.records_dir}")


@app.command("analyze")
def analyze_cmd(
    experiment: ExpArg,
    resamples: Annotated[int | None, typer.Option(
        help="Bootstrap resamples (default: the manifest's protocol).")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the bootstrap and Monte-Carlo draws.")] = 0,
    allow_incomplete: Annotated[bool, typer.Option(
        "--allow-incomplete", help="Analyse even when records are missing (tables say so).")
    ] = False,
    experiments_dir: ExperimentsDirOpt = Path("experiments"),
    manifests_dir: ManifestsDirOpt = Path("manifests"),
    results_dir: ResultsDirOpt = Path("results"),
) -> None:
    """Tables and figures of an experiment's records (results/EXP/tables, figures)."""
    from mira.workspace import analyze_experiment

    if resamples is not None and resamples < 100:
        raise InputError(f"--resamples {resamples}: use at least 100")
    result = analyze_experiment(experiment, experiments_dir, manifests_dir, results_dir,
                                resamples=resamples, seed=seed,
                                allow_incomplete=allow_incomplete)
    typer.echo(result.text())


@maps_app.command("export")
def maps_export(
    experiment: ExpArg,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.",
                                      show_default=False)],
    experiments_dir: ExperimentsDirOpt = Path("experiments"),
    manifests_dir: ManifestsDirOpt = Path("manifests"),
) -> None:
    """Write every map of an experiment's manifest as a Moving AI .map file."""
    from mira.campaign.manifest import export_maps
    from mira.workspace import ensure_manifest

    written = export_maps(ensure_manifest(experiment, experiments_dir, manifests_dir), out)
    typer.echo(f"wrote {len(written)} files to {out}/")


@app.command("algorithms")
def algorithms() -> None:
    """List every registered planner with a one-line description."""
    from mira.planners.registry import REGISTRY

    for spec in REGISTRY.values():
        extra = f" [profiles: {', '.join(spec.profiles)}]" if len(spec.profiles) > 1 else ""
        typer.echo(f"{spec.name:26s} {spec.description}{extra}")


@app.command("plan")
def plan(
    map_path: MapArg,
    poses: Annotated[str, typer.Option(help='Ordered poses "r,c;r,c;..." (q0 first).',
                                       show_default=False)],
    algorithm: Annotated[str, typer.Option("--algorithm", "-a",
                                           help="Planner (see `mira algorithms`).")] = "astar",
    profile: Annotated[str | None, typer.Option(
        help="Planner profile (default: the algorithm's first).")] = None,
    seed: Annotated[int, typer.Option(help="Planner seed.")] = 0,
    ceiling: Annotated[int | None, typer.Option(
        help="Resident-node ceiling (graph planners).")] = None,
    deadline: Annotated[float, typer.Option(help="Deadline per mission, seconds.")] = DEADLINE_S,
    as_json: JsonOpt = False,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", help="Write the paths file (accepted by `mira verify`).")] = None,
    plot: Annotated[Path | None, typer.Option(help="Draw the result as PNG.")] = None,
    close: Annotated[list[str], typer.Option(
        "--close", help="Apply a closure event from <map>.closures.json before a leg, "
        "EVENT:LEG (LEG counts from 1; repeatable; planners that support map updates).")
    ] = [],  # noqa: B006
) -> None:
    """Plan an ordered mission leg by leg, validate it independently, compare with A*."""
    from mira.evaluate.mission import evaluate_mission
    from mira.grid.io import load_grid
    from mira.grid.missions import check_poses, format_poses, parse_poses
    from mira.planners.registry import get_spec
    from mira.util.seeding import rng_for
    from mira.validate.paths_file import write_paths_file
    from mira.warmup import warm_up

    _require_suffix(out, (".json",), "--out")
    _require_suffix(plot, (".png",), "--plot")
    get_spec(algorithm).factory(profile)
    if ceiling is not None and ceiling < 1:
        raise InputError(f"--ceiling {ceiling}: must be a positive number of nodes")
    if not deadline > 0:
        raise InputError(f"--deadline {deadline}: must be positive")
    grid = load_grid(map_path)
    pose_arr = parse_poses(poses)
    check_poses(grid, pose_arr)
    updates = _closure_updates(map_path, grid, close, len(pose_arr) - 1, algorithm)
    rng = rng_for("plan", grid.digest(), format_poses(pose_arr), algorithm, seed)
    warm_up()
    ev = evaluate_mission(grid, pose_arr, algorithm, rng, seed=seed, node_ceiling=ceiling,
                          deadline_s=deadline, profile=profile, updates=updates)
    doc = ev.to_json()
    if out is not None:
        write_paths_file(out, pose_arr, ev.legs_waypoints(), algorithm=algorithm, seed=seed)
    if plot is not None:
        from mira.plotting import plot_map

        title = (f"{grid.name}: {algorithm} ({'validated' if ev.validated else ev.result.status}"
                 f", length {ev.path_length:.1f})")
        plot_map(grid, plot, poses=pose_arr, legs=[leg.waypoints for leg in ev.result.legs],
                 title=title, roadmap=_roadmap_of(ev.result))
    if as_json:
        _print_json(doc)
    else:
        typer.echo(_plan_text(doc))


def _roadmap_of(result):
    """The final roadmap of a roadmap planner's run, for --plot (None for other planners)."""
    from mira.planners.graph.roadmap import RoadmapView

    return result.artifacts if isinstance(result.artifacts, RoadmapView) else None


def _closure_updates(map_path: Path, grid, items: list[str], n_legs: int, algorithm: str):
    """Parse --close EVENT:LEG items against the map's closures sidecar."""
    if not items:
        return []
    from mira.grid.io import closures_path, load_closures
    from mira.planners.base import MapUpdate
    from mira.planners.registry import supports_updates

    if not supports_updates(algorithm):
        raise InputError(f"--close: algorithm '{algorithm}' does not take map updates")
    closures = load_closures(map_path, shape=grid.shape)
    updates = []
    for item in items:
        name, sep, leg = item.rpartition(":")
        if not sep or not leg.strip().isdigit():
            raise InputError(f"--close '{item}': expected EVENT:LEG, e.g. gate-lower:5")
        if name not in closures:
            raise InputError(f"--close '{item}': no event '{name}' in "
                             f"{closures_path(map_path)} (events: "
                             f"{', '.join(closures) or 'none'})")
        k = int(leg)
        if not 1 <= k <= n_legs:
            raise InputError(f"--close '{item}': LEG must be between 1 and {n_legs}")
        updates.append(MapUpdate(k - 1, closures[name], name))
    return updates


def _plan_text(doc: dict) -> str:
    ratio = f"{doc['ref_ratio']:.4f}" if doc["ref_ratio"] is not None else "n/a"
    lines = [
        f"algorithm:  {doc['algorithm']} (seed {doc['seed']})",
        f"status:     {doc['status']}" + (f" ({doc['failure_reason']})"
                                          if doc["failure_reason"] else ""),
        f"validated:  {doc['validated']}",
        f"legs:       {doc['legs_completed']}/{len(doc['leg_results'])}",
        f"length:     {doc['path_length']:.3f} cells (A* reference "
        f"{doc['reference_length'] or float('nan'):.3f}, ratio {ratio})",
        f"wall time:  {doc['wall_time_s'] * 1000:.2f} ms",
        f"checks:     {doc['collision_checks']} collision, {doc['search_expansions']} expansions",
    ]
    for ev in doc.get("events", []):
        lines.append(f"event:      {ev['name']} before leg {ev['leg'] + 1} ({ev['method']}): "
                     f"{ev['event_time_s'] * 1000:.2f} ms, {ev['nodes_added']} nodes added")
    return "\n".join(lines)


@app.command("verify")
def verify(
    map_path: MapArg,
    paths: Annotated[Path, typer.Argument(
        help='Paths file: {"poses": [[r,c],...], "legs": [[[r,c],...],...]}.',
        show_default=False)],
    as_json: JsonOpt = False,
) -> None:
    """Independently validate a paths file from any planner. Exit 0 valid, 1 invalid."""
    from mira.grid.io import load_grid
    from mira.validate.paths_file import read_paths_file
    from mira.validate.validator import validate_mission

    grid = load_grid(map_path)
    pf = read_paths_file(paths)
    rep = validate_mission(grid, pf.poses, pf.legs)
    if as_json:
        _print_json(rep.to_dict())
    else:
        for key, value in rep.to_dict().items():
            typer.echo(f"{key:20s} {value}")
    if not rep.valid:
        raise typer.Exit(1)


def main(argv: list[str] | None = None) -> None:
    """Console entry point: bad input -> one message on stderr, exit 2."""
    try:
        app(args=argv, prog_name="mira")
    except InputError as exc:
        typer.echo(f"mira: error: {exc}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
