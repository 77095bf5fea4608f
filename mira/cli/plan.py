"""`mira algorithms / plan / verify`: plan one mission and validate a paths file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mira.campaign.spec import DEADLINE_S, LIMITS
from mira.cli.common import (
    JsonOpt,
    MapArg,
    app,
    number_option,
    print_json,
    require_suffix,
)
from mira.errors import InputError

FRAMES = ("cells", "world")
FrameOpt = Annotated[str, typer.Option(
    "--frame", help="Pose frame: cells (row,col) or world (x,y in metres in the map frame of "
    "a ROS YAML map: origin = the lower-left pixel's corner, y up).")]


@app.command("algorithms")
def algorithms() -> None:
    """List every planner: the built-ins, then the plug-ins installed packages register
    (entry-point group `mira.planners`), each with where it comes from."""
    from mira.planners.registry import REGISTRY, installed_plugins

    for spec in REGISTRY.values():
        extra = f" [profiles: {', '.join(spec.profiles)}]" if len(spec.profiles) > 1 else ""
        typer.echo(f"{spec.name:26s} {spec.description}{extra}")
    plugins = installed_plugins()
    if plugins:
        typer.echo("\ninstalled plug-ins (entry points, group mira.planners):")
    for name, spec in plugins.items():
        if isinstance(spec, InputError):
            typer.echo(f"{name:26s} not loadable: {spec}")
        else:
            typer.echo(f"{name:26s} {spec.description}\n{'':26s} from: {spec.source}")


def _plugin_algorithm(algorithm: str, command: str | None) -> str:
    """The algorithm name `mira plan` runs: a registered one, a `module:Class` plug-in
    (importable from the current folder too) or an external program (`--command`)."""
    import shlex

    from mira.planners.plugins import is_entry_target
    from mira.planners.registry import get_spec, register_plugin

    if command is not None:
        if algorithm != "astar":
            raise InputError("give either --algorithm or --command, not both")
        argv = shlex.split(command)
        if not argv:
            raise InputError("--command: must name a program, e.g. --command './my_planner'")
        name = Path(argv[0]).name
        register_plugin(name, command=argv, base_dir=Path.cwd())
        return name
    if is_entry_target(algorithm):
        register_plugin(algorithm, entry=algorithm, base_dir=Path.cwd())
        return algorithm
    get_spec(algorithm)
    return algorithm


@app.command("plan")
def plan(
    map_path: MapArg,
    poses: Annotated[str, typer.Option(
        help='Ordered poses "r,c;r,c;..." (q0 first); with --frame world "x,y;x,y;..." in '
             'metres.', show_default=False)],
    algorithm: Annotated[str, typer.Option(
        "--algorithm", "-a", help="Planner (see `mira algorithms`), or a plug-in class "
        "module:Class (importable from the current folder).")] = "astar",
    command: Annotated[str | None, typer.Option(
        help='An external planner program speaking JSON Lines (docs/planner-protocol.md), '
             'e.g. "./my_planner --flag"; run in the current folder.')] = None,
    profile: Annotated[str | None, typer.Option(
        help="Planner profile (default: the algorithm's first).")] = None,
    seed: Annotated[int, number_option("--seed", help="Planner seed.")] = 0,
    ceiling: Annotated[int | None, number_option(
        "--ceiling", help="Resident-node ceiling (graph planners).")] = None,
    deadline: Annotated[float, number_option(
        "--deadline", help="Deadline per mission, seconds.")] = DEADLINE_S,
    as_json: JsonOpt = False,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", help="Write the paths file (accepted by `mira verify`).")] = None,
    plot: Annotated[Path | None, typer.Option(help="Draw the result as PNG.")] = None,
    close: Annotated[list[str], typer.Option(
        "--close", help="Apply a closure event from <map>.closures.json before a leg, "
        "EVENT:LEG (LEG counts from 1; repeatable; planners that support map updates).")
    ] = [],  # noqa: B006
    frame: FrameOpt = "cells",
) -> None:
    """Plan an ordered mission leg by leg, validate it independently, compare with A*."""
    from mira.evaluate.mission import evaluate_mission
    from mira.grid.io import load_grid
    from mira.grid.missions import format_poses
    from mira.planners.registry import get_spec
    from mira.util.seeding import rng_for
    from mira.validate.paths_file import write_paths_file
    from mira.validate.world_paths import write_world_paths_file
    from mira.warmup import warm_up

    _check_frame(frame)
    require_suffix(out, (".json",), "--out")
    require_suffix(plot, (".png",), "--plot")
    algorithm = _plugin_algorithm(algorithm, command)
    get_spec(algorithm).factory(profile)
    grid = load_grid(map_path)
    mframe = _map_frame(grid, frame)
    pose_arr = _cell_poses(poses, mframe)
    if len(pose_arr) > LIMITS.targets + 1:
        raise InputError(f"--poses: {len(pose_arr):,d} poses is more than the limit of "
                         f"{LIMITS.targets + 1:,d}")
    if ceiling is not None and ceiling > grid.free_count:
        raise InputError(f"--ceiling {ceiling:,d}: more than the map's {grid.free_count:,d} "
                         f"free cells ({map_path})")
    _check_poses(grid, pose_arr, mframe)
    updates = _closure_updates(map_path, grid, close, len(pose_arr) - 1, algorithm)
    rng = rng_for("plan", grid.digest(), format_poses(pose_arr), algorithm, seed)
    warm_up()
    _prepare_with_notice(grid, algorithm, profile, ceiling)
    ev = evaluate_mission(grid, pose_arr, algorithm, rng, seed=seed, node_ceiling=ceiling,
                          deadline_s=deadline, profile=profile, updates=updates)
    doc = ev.to_json() if mframe is None else _with_world(ev.to_json(), mframe)
    if out is not None and mframe is not None:
        write_world_paths_file(out, mframe, pose_arr, ev.legs_waypoints(), algorithm=algorithm,
                               seed=seed)
    elif out is not None:
        write_paths_file(out, pose_arr, ev.legs_waypoints(), algorithm=algorithm, seed=seed)
    if plot is not None:
        from mira.plotting import plot_map

        title = (f"{grid.name}: {algorithm} ({'validated' if ev.validated else ev.result.status}"
                 f", length {ev.path_length:.1f})")
        plot_map(grid, plot, poses=pose_arr, legs=[leg.waypoints for leg in ev.result.legs],
                 title=title, roadmap=_roadmap_of(ev.result))
    if as_json:
        print_json(doc)
    else:
        typer.echo(_plan_text(doc))


def _check_frame(frame: str) -> None:
    """InputError unless --frame names a known frame."""
    if frame not in FRAMES:
        raise InputError(f"--frame {frame!r}: expected one of {', '.join(FRAMES)}")


def _map_frame(grid, frame: str):
    """The map's MapFrame with --frame world (InputError when it has none), else None."""
    from mira.grid.frame import MapFrame

    return MapFrame.of_grid(grid) if frame == "world" else None


def _cell_poses(text: str, mframe):
    """--poses as (n, 2) cells: parsed as cells, or as world points converted to cells."""
    from mira.grid.frame import parse_world_poses, world_poses_to_cells
    from mira.grid.missions import parse_poses

    if mframe is None:
        return parse_poses(text)
    return world_poses_to_cells(mframe, parse_world_poses(text))


def _check_poses(grid, pose_arr, mframe) -> None:
    """`check_poses`, naming the world points beside their cells with --frame world."""
    from mira.grid.frame import world_points
    from mira.grid.missions import check_poses

    try:
        check_poses(grid, pose_arr)
    except InputError as exc:
        if mframe is None:
            raise
        where = "; ".join(f"{x:g},{y:g} m -> cell {r},{c}" for (x, y), (r, c) in zip(
            world_points(mframe.cells_to_world(pose_arr)), pose_arr.tolist(), strict=True))
        raise InputError(f"{exc} (cell centres of the world poses: {where})") from None


def _with_world(doc: dict, mframe) -> dict:
    """The plan JSON with the map frame beside the cells: poses and legs in metres (cell
    centres) and every length also in metres."""
    from mira.grid.frame import world_points

    m = mframe.metres
    doc = dict(doc)
    doc["frame"] = "world"
    doc["map_frame"] = mframe.to_dict()
    doc["poses_m"] = world_points(mframe.cells_to_world(doc["poses"]))
    doc["legs_m"] = [world_points(mframe.cells_to_world(leg)) for leg in doc["legs"]]
    for key in ("path_length", "reference_length", "validated_path_length", "min_clearance"):
        doc[f"{key}_m"] = m(doc.get(key))
    doc["leg_results"] = [{**leg, "length_m": m(leg["length"]),
                           "reference_length_m": m(leg["reference_length"])}
                          for leg in doc["leg_results"]]
    return doc


def _prepare_with_notice(grid, algorithm: str, profile: str | None,
                         ceiling: int | None) -> None:
    """Build the planner's per-map preparation (cached for the run that follows), saying so on
    stderr when it takes more than a second (large maps)."""
    import threading
    import time

    from mira.evaluate.mission import planning_call

    call = planning_call(grid, algorithm, profile=profile, node_ceiling=ceiling)
    t0 = time.perf_counter()
    notice = threading.Timer(1.0, lambda: typer.echo(
        f"preparing {grid.height:,d} x {grid.width:,d} map for {algorithm} "
        "(clearance, components, guide pyramid; done once per map) ...", err=True))
    notice.daemon = True
    notice.start()
    try:
        call.prepare()
    finally:
        notice.cancel()
    took = time.perf_counter() - t0
    if took > 1.0:
        typer.echo(f"map prepared in {took:.1f} s", err=True)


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
        *([f"metres:     {doc['path_length_m']:.3f} m (A* reference "
           f"{doc['reference_length_m'] or float('nan'):.3f} m)"] if "path_length_m" in doc
          else []),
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
        help='Paths file: {"poses": [[r,c],...], "legs": [[[r,c],...],...]}; with --frame '
             'world [x,y] in metres.', show_default=False)],
    as_json: JsonOpt = False,
    frame: FrameOpt = "cells",
) -> None:
    """Independently validate a paths file from any planner. Exit 0 valid, 1 invalid."""
    from mira.grid.io import load_grid
    from mira.validate.validator import validate_mission

    _check_frame(frame)
    grid = load_grid(map_path)
    mframe = _map_frame(grid, frame)
    pf = _read_paths(paths, mframe)
    rep = rep_doc = validate_mission(grid, pf.poses, pf.legs).to_dict()
    if mframe is not None:
        rep_doc = {**rep, "frame": "world", "resolution": mframe.resolution,
                   "path_length_m": mframe.metres(rep["path_length"]),
                   "min_clearance_m": mframe.metres(rep["min_clearance"])}
    if as_json:
        print_json(rep_doc)
    else:
        for key, value in rep_doc.items():
            typer.echo(f"{key:20s} {value}")
    if not rep["valid"]:
        raise typer.Exit(1)


def _read_paths(paths: Path, mframe):
    """The paths file as cells: the cells format, or world points (--frame world)."""
    from mira.validate.paths_file import read_paths_file
    from mira.validate.world_paths import WORLD, file_frame, read_world_paths_file

    if mframe is not None:
        return read_world_paths_file(paths, mframe)
    try:
        return read_paths_file(paths)
    except InputError as exc:
        if file_frame(paths) == WORLD:
            raise InputError(f"{paths}: is in the map frame (\"frame\": \"world\", metres): "
                             "verify it with --frame world") from None
        raise exc
