"""Figures of maps, missions and delivered paths (the paper's Fig. 1 style)."""

from __future__ import annotations

import os
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402

from mira.grid.occupancy import OccupancyGrid  # noqa: E402
from mira.util.atomic import atomic_path  # noqa: E402

DEPLOY_COLOUR = "#1f5fbf"
TARGET_COLOUR = "#ff7f50"
PATH_COLOUR = "#2a9d8f"
CLOSURE_COLOURS = ("#e63946", "#8338ec", "#fb8500", "#118ab2")


def _figure(grid: OccupancyGrid):
    scale = 8.0 / max(grid.width, grid.height)
    fig, ax = plt.subplots(figsize=(max(3.0, grid.width * scale), max(3.0, grid.height * scale)))
    ax.imshow(grid.free, cmap=ListedColormap(["#3a3a3a", "#ffffff"]), vmin=0, vmax=1,
              interpolation="nearest", origin="upper")
    ax.set_xlim(-0.5, grid.width - 0.5)
    ax.set_ylim(grid.height - 0.5, -0.5)
    ax.set_xlabel("column")
    ax.set_ylabel("row")
    return fig, ax


def _draw_poses(ax, poses: np.ndarray) -> None:
    if poses is None or len(poses) == 0:
        return
    ax.plot(poses[:, 1], poses[:, 0], linestyle="--", color="#555555", linewidth=0.9,
            zorder=3, label="visit order")
    ax.scatter([poses[0, 1]], [poses[0, 0]], s=90, marker="o", color=DEPLOY_COLOUR,
               edgecolor="black", zorder=5, label="deployment $q_0$")
    if len(poses) > 1:
        ax.scatter(poses[1:, 1], poses[1:, 0], s=80, marker="D", color=TARGET_COLOUR,
                   edgecolor="black", zorder=5, label="inspection poses")
    for k, (r, c) in enumerate(poses):
        ax.annotate(str(k), (c, r), xytext=(4, 4), textcoords="offset points", fontsize=8,
                    fontweight="bold", zorder=6)


def _draw_closures(ax, closures: dict[str, np.ndarray]) -> None:
    for k, (name, cells) in enumerate(sorted(closures.items())):
        cells = np.asarray(cells).reshape(-1, 2)
        if len(cells):
            ax.scatter(cells[:, 1], cells[:, 0], s=6, marker="s",
                       color=CLOSURE_COLOURS[k % len(CLOSURE_COLOURS)], zorder=2,
                       label=f"closure: {name}")


def _draw_legs(ax, legs: Sequence[np.ndarray]) -> None:
    first = True
    for leg in legs:
        leg = np.asarray(leg).reshape(-1, 2)
        if len(leg) >= 2:
            ax.plot(leg[:, 1], leg[:, 0], color=PATH_COLOUR, linewidth=2.0, zorder=4,
                    label="delivered path" if first else None)
            first = False


def save_figure(fig, out: str | os.PathLike) -> None:
    """Write a figure as PNG atomically and close it."""
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=130, bbox_inches="tight")
    plt.close(fig)


def _draw_roadmap(ax, roadmap) -> None:
    """Sampling density (the paper's Fig. 2 style), roadmap edges and nodes, refinement nodes."""
    density = roadmap.density
    if density is not None:
        dens = np.ma.masked_where(density <= 0, density)
        im = ax.imshow(dens, cmap="magma_r", alpha=0.55, interpolation="nearest", zorder=1)
        plt.colorbar(im, ax=ax, fraction=0.03, pad=0.02, label="sampling PMF p(x)")
    if len(roadmap.edges):
        segs = roadmap.edges[:, :, ::-1].astype(float)
        from matplotlib.collections import LineCollection

        ax.add_collection(LineCollection(segs, colors="#8d99ae", linewidths=0.5, zorder=2,
                                         label="roadmap edges"))
    if len(roadmap.cells):
        ax.scatter(roadmap.cells[:, 1], roadmap.cells[:, 0], s=8, color="#264653", zorder=3,
                   label=f"nodes ({len(roadmap.cells)})")
    if len(roadmap.refined):
        ax.scatter(roadmap.refined[:, 1], roadmap.refined[:, 0], s=18, marker="^",
                   color="#e76f51", zorder=3, label=f"refinement nodes ({len(roadmap.refined)})")


def plot_map(
    grid: OccupancyGrid,
    out: str | os.PathLike,
    poses: np.ndarray | None = None,
    legs: Sequence[np.ndarray] = (),
    closures: dict[str, np.ndarray] | None = None,
    title: str | None = None,
    roadmap=None,
) -> None:
    """Draw obstacles, closure cells, a roadmap with its density, poses and delivered legs."""
    fig, ax = _figure(grid)
    if roadmap is not None:
        _draw_roadmap(ax, roadmap)
    if closures:
        _draw_closures(ax, closures)
    _draw_legs(ax, legs)
    if poses is not None:
        _draw_poses(ax, np.asarray(poses).reshape(-1, 2))
    ax.set_title(title or grid.name or "map")
    handles, _ = ax.get_legend_handles_labels()
    if handles:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=8,
                  frameon=False)
    save_figure(fig, out)
