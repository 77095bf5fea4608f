"""`mira algorithms / plan / verify`: plan one mission and validate a paths file."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mira.cli.common import (
    JsonOpt,
    MapArg,
    number_option,
    print_json,
    require_suffix,
)
from mira.errors import InputError
from mira.util.protocol import DEADLINE_S

FrameOpt = Annotated[str, typer.Option(
    "--frame", help="Pose frame: cells (row,col) or world (x,y in metres in the map frame of "
    "a ROS YAML map: origin = the lower-left pixel's corner, y up).")]


def algorithms(
    name: Annotated[str | None, typer.Argument(
        help="Show this algorithm's profiles and parameters (name, type, default, range).",
        show_default=False)] = None,
) -> None:
    """List every planner: the built-ins, then the plug-ins installed packages register
    (entry-point group `mira.planners`), each with where it comes from; with a NAME, that
    planner's profiles and its parameters, the keys a definition's `overrides:` can set."""
    from mira.planners.registry import REGISTRY, get_spec, installed_plugins

    if name is not None:
        from mira.planners.parameters import declared_parameters

        spec = get_spec(name)
        typer.echo(f"{spec.name}: {spec.describe()}")
        for profile in spec.profiles:
            params = declared_parameters(spec.factory(profile))
            typer.echo(f"\nprofile {profile}: {len(params)} parameters")
            for p in params.values():
                typer.echo(f"  {p.name:28s} {p.kind:12s} {p.default!r:>14}  {p.range_text()}")
        return
    for spec in REGISTRY.values():
        extra = f" [profiles: {', '.join(spec.profiles)}]" if len(spec.profiles) > 1 else ""
        typer.echo(f"{spec.name:26s} {spec.describe()}{extra}")
    plugins = installed_plugins()
    if plugins:
        typer.echo("\ninstalled plug-ins (entry points, group mira.planners):")
    for pname, pspec in plugins.items():
        if isinstance(pspec, InputError):
            typer.echo(f"{pname:26s} not loadable: {pspec}")
        else:
            typer.echo(f"{pname:26s} {pspec.describe()}\n{'':26s} from: {pspec.source}")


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
    from mira.evaluate.plan_request import PlanRequest, plan_request
    from mira.validate.paths_file import write_paths_file
    from mira.validate.world_paths import write_world_paths_file

    require_suffix(out, (".json",), "--out")
    require_suffix(plot, (".png",), "--plot")
    req = PlanRequest(map_path, poses, algorithm, command, profile, seed, ceiling, deadline,
                      tuple(close), frame)
    res = plan_request(req, notice=lambda line: typer.echo(line, err=True))
    legs = res.evaluation.legs_waypoints()
    if out is not None and res.frame is not None:
        write_world_paths_file(out, res.frame, res.poses, legs, algorithm=res.algorithm,
                               seed=seed)
    elif out is not None:
        write_paths_file(out, res.poses, legs, algorithm=res.algorithm, seed=seed)
    if plot is not None:
        _plot(res, plot)
    if as_json:
        print_json(res.doc)
    else:
        typer.echo(_plan_text(res.doc))


def _plot(res, path: Path) -> None:
    """Draw the map, the route and a roadmap planner's final roadmap."""
    from mira.planners.graph.roadmap import RoadmapView
    from mira.plotting import plot_map

    ev = res.evaluation
    title = (f"{res.grid.name}: {res.algorithm} ("
             f"{'validated' if ev.validated else ev.result.status}, length "
             f"{ev.path_length:.1f})")
    roadmap = ev.result.artifacts if isinstance(ev.result.artifacts, RoadmapView) else None
    plot_map(res.grid, path, poses=res.poses, legs=[leg.waypoints for leg in ev.result.legs],
             title=title, roadmap=roadmap)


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


def verify(
    map_path: MapArg,
    paths: Annotated[Path, typer.Argument(
        help='Paths file: {"poses": [[r,c],...], "legs": [[[r,c],...],...]}; with --frame '
             'world [x,y] in metres.', show_default=False)],
    as_json: JsonOpt = False,
    frame: FrameOpt = "cells",
) -> None:
    """Independently validate a paths file from any planner. Exit 0 valid, 1 invalid."""
    from mira.evaluate.plan_request import map_frame
    from mira.grid.map_files import load_grid
    from mira.validate.validator import validate_mission
    from mira.validate.world_paths import read_paths_in_frame

    grid = load_grid(map_path)
    mframe = map_frame(grid, frame)
    pf = read_paths_in_frame(paths, mframe)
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
