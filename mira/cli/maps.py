"""`mira maps ...` and `mira missions ...`: generate, inspect, draw, export maps; draw missions."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from mira.campaign.spec import LIMITS
from mira.cli.common import (
    ExpArg,
    ExperimentsDirOpt,
    JsonOpt,
    ManifestsDirOpt,
    MapArg,
    number_option,
    parse_params,
    print_json,
    require_suffix,
)
from mira.util.folders import EXPERIMENTS_DIR, MANIFESTS_DIR


def maps_families() -> None:
    """List the procedural map families and their parameters."""
    from mira.grid.families import family_help, family_names

    typer.echo("\n\n".join(family_help(name) for name in family_names()))


def maps_generate(
    family: Annotated[str, typer.Argument(help="Family name (see `mira maps families`).",
                                          show_default=False)],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output map: .npy or .map.",
                                      show_default=False)],
    seed: Annotated[int, number_option("--seed", help="Generator seed.")] = 0,
    height: Annotated[int, number_option("--height", help="Rows.")] = 96,
    width: Annotated[int, number_option("--width", help="Columns.")] = 128,
    param: Annotated[list[str], typer.Option(
        "--param", "-p", help="Override a family parameter, KEY=VALUE (repeatable).")] = [],  # noqa: B006
    allow_large: Annotated[bool, typer.Option(
        "--allow-large", help=f"Allow maps of more than {LIMITS.map_cells:,d} cells.")] = False,
) -> None:
    """Generate a seeded map; closure events (gate-closure) go to <out>.closures.json."""
    from mira.campaign.bounds import check_map_size
    from mira.grid.families import generate_map
    from mira.grid.map_files import closures_path, save_closures, save_grid

    require_suffix(out, (".npy", ".map"), "--out")
    check_map_size(height, width, allow_large)
    gm = generate_map(family, seed, height, width, **parse_params(param))
    save_grid(gm.grid, out)
    msg = f"wrote {out} ({gm.grid.height}x{gm.grid.width}, {100 * gm.grid.free_fraction:.1f}% free)"
    if gm.closures:
        save_closures(gm.closures, out)
        msg += f" and {closures_path(out)} ({', '.join(sorted(gm.closures))})"
    typer.echo(msg)


def maps_info(map_path: MapArg, as_json: JsonOpt = False) -> None:
    """Size, free fraction and 4-connected free components of a map."""
    from mira.grid.map_files import load_grid
    from mira.grid.summary import map_info

    info = map_info(load_grid(map_path))
    if as_json:
        print_json(info.to_dict())
    else:
        typer.echo(info.to_text())


def maps_show(
    map_path: MapArg,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output PNG.", show_default=False)],
    poses: Annotated[str | None, typer.Option(
        help='Ordered poses "r,c;r,c;...", drawn numbered in visit order.')] = None,
) -> None:
    """Draw a map (obstacles, closure cells if any, poses in visit order) as PNG."""
    from mira.grid.map_files import load_closures, load_grid
    from mira.grid.missions import check_in_bounds, parse_poses
    from mira.plotting import plot_map

    require_suffix(out, (".png",), "--out")
    grid = load_grid(map_path)
    pose_arr = None
    if poses is not None:
        pose_arr = parse_poses(poses)
        check_in_bounds(grid, pose_arr)
    closures = load_closures(map_path, shape=grid.shape)
    plot_map(grid, out, poses=pose_arr, closures=closures)
    typer.echo(f"wrote {out}")


def missions_generate(
    map_path: MapArg,
    pattern: Annotated[str, typer.Option(
        help="cross-zone, distributed, clustered, random or alternating.")] = "random",
    targets: Annotated[int, number_option(
        "--targets", limits=LIMITS, help="Number of inspection targets (legs).")] = 6,
    seed: Annotated[int, number_option("--seed", help="Mission seed.")] = 0,
    clearance: Annotated[float, number_option(
        "--clearance", help="Minimum pose clearance, cells.")] = 1.5,
    min_separation: Annotated[float, number_option(
        "--min-separation", help="Minimum pose spacing, cells.")] = 6.0,
    as_json: JsonOpt = False,
) -> None:
    """Draw an ordered mission (deployment pose + targets) and print it as --poses text."""
    from mira.grid.families import closure_keep_out
    from mira.grid.map_files import load_closures, load_grid
    from mira.grid.missions import format_poses, generate_mission

    grid = load_grid(map_path)
    closures = load_closures(map_path, shape=grid.shape)
    keep_out = closure_keep_out(closures, grid.shape) if closures else None
    mission = generate_mission(grid, pattern, targets, seed, clearance=clearance,
                               min_separation=min_separation, keep_out=keep_out)
    if as_json:
        print_json({"pattern": mission.pattern, "seed": mission.seed,
                     "poses": mission.poses.tolist()})
    else:
        typer.echo(format_poses(mission.poses))




def maps_export(
    experiment: ExpArg,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.",
                                      show_default=False)],
    experiments_dir: ExperimentsDirOpt = EXPERIMENTS_DIR,
    manifests_dir: ManifestsDirOpt = MANIFESTS_DIR,
) -> None:
    """Write every map of an experiment's manifest as a Moving AI .map file."""
    from mira.campaign.manifest import export_maps
    from mira.pipeline import ensure_manifest

    written = export_maps(ensure_manifest(experiment, experiments_dir, manifests_dir), out)
    typer.echo(f"wrote {len(written)} files to {out}/")
