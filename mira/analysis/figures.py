"""Analysis figures (matplotlib Agg): paired-mean dumbbells, rainclouds, time vs path ratio.

The functions take prepared numbers (the experiment modules compute them through
``mira.analysis.stats`` and ``mira.analysis.inference``) and write a PNG atomically; jitter
uses a seeded generator, so a figure is the same for the same inputs and seed.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.ticker import NullFormatter  # noqa: E402
from scipy.stats import gaussian_kde  # noqa: E402

from mira.util.atomic import atomic_path  # noqa: E402

MIRA_COLOUR = "#00a6c8"
"""MIRA-PRM dots (cyan, as in the paper)."""
BASELINE_COLOUR = "#9ad39a"
"""Comparator dots (pale green, as in the paper)."""
EDGE_COLOUR = "#2b2b2b"
CLOUD_COLOURS = ("#4c9f70", "#e09f3e", "#9e2a2b", "#335c81", "#6d597a")


def save_png(fig: plt.Figure, out: str | os.PathLike) -> None:
    """Write a figure as PNG atomically (no software metadata) and close it."""
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=130, bbox_inches="tight",
                    metadata={"Software": None})
    plt.close(fig)


# ------------------------------------------------------------------------------- dumbbell


@dataclass(frozen=True)
class PairedMean:
    """One dumbbell row: a comparator's mean and MIRA's mean over the same n units."""

    comparator: str
    baseline: float
    mira: float
    n: int


@dataclass(frozen=True)
class DumbbellPanel:
    """One panel of the dumbbell figure."""

    title: str
    xlabel: str
    rows: Sequence[PairedMean]
    log: bool = False


def _dumbbell_panel(ax: plt.Axes, panel: DumbbellPanel) -> None:
    """Comparator and MIRA dots joined by a line, one row per comparator, n on the right."""
    y = np.arange(len(panel.rows))[::-1]
    for yi, row in zip(y, panel.rows, strict=True):
        ax.plot([row.baseline, row.mira], [yi, yi], color="#9a9a9a", linewidth=2, zorder=1)
        ax.scatter([row.baseline], [yi], s=70, color=BASELINE_COLOUR, edgecolor=EDGE_COLOUR,
                   zorder=2, label="comparator" if yi == y[0] else None)
        ax.scatter([row.mira], [yi], s=70, color=MIRA_COLOUR, edgecolor=EDGE_COLOUR,
                   zorder=3, label="MIRA-PRM" if yi == y[0] else None)
        ax.annotate(f"n={row.n}", (1.01, yi), xycoords=("axes fraction", "data"),
                    va="center", fontsize=8)
    ax.set_yticks(y, [r.comparator for r in panel.rows])
    ax.set_ylim(-0.6, len(panel.rows) - 0.4)
    if panel.log:
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_title(panel.title, fontsize=10)
    ax.set_xlabel(panel.xlabel)
    ax.grid(axis="x", alpha=0.3)


def dumbbell(panels: Sequence[DumbbellPanel], out: str | os.PathLike, title: str) -> None:
    """Paired means per comparator (comparator vs MIRA over the same units), one panel each."""
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.2), squeeze=False)
    for ax, panel in zip(axes[0], panels, strict=True):
        _dumbbell_panel(ax, panel)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, frameon=False,
               bbox_to_anchor=(0.5, -0.08))
    fig.suptitle(title)
    fig.tight_layout()
    save_png(fig, out)


# ------------------------------------------------------------------------------- raincloud


@dataclass(frozen=True)
class RaincloudPanel:
    """One panel of the raincloud figure: per group (comparator), the unit-level effects."""

    title: str
    ylabel: str
    groups: Sequence[tuple[str, np.ndarray]]


def _half_violin(ax: plt.Axes, x: float, v: np.ndarray, colour: str) -> None:
    """A KDE half violin to the right of ``x`` (skipped for fewer than 2 distinct values)."""
    if len(v) < 2 or np.ptp(v) == 0:
        return
    grid = np.linspace(v.min(), v.max(), 200)
    dens = gaussian_kde(v)(grid)
    ax.fill_betweenx(grid, x + 0.05, x + 0.05 + 0.35 * dens / dens.max(), color=colour,
                     alpha=0.45, linewidth=0)


def _box(ax: plt.Axes, x: float, v: np.ndarray) -> None:
    """Median and interquartile box with whiskers to the 5th-95th percentiles."""
    q05, q25, q50, q75, q95 = np.percentile(v, [5, 25, 50, 75, 95])
    ax.add_patch(plt.Rectangle((x - 0.04, q25), 0.08, max(q75 - q25, 1e-12), fill=False,
                               edgecolor=EDGE_COLOUR, linewidth=1, zorder=3))
    ax.plot([x - 0.04, x + 0.04], [q50, q50], color=EDGE_COLOUR, linewidth=2, zorder=4)
    ax.plot([x, x], [q05, q25], color=EDGE_COLOUR, linewidth=1, zorder=3)
    ax.plot([x, x], [q75, q95], color=EDGE_COLOUR, linewidth=1, zorder=3)


def _raincloud_panel(ax: plt.Axes, panel: RaincloudPanel, rng: np.random.Generator) -> None:
    """Jittered points left of each group, its box, and a half violin to the right."""
    for i, (_, values) in enumerate(panel.groups):
        v = np.asarray(values, dtype=float)
        v = v[np.isfinite(v)]
        colour = CLOUD_COLOURS[i % len(CLOUD_COLOURS)]
        jitter = rng.uniform(-0.07, 0.07, size=len(v))
        ax.scatter(i - 0.2 + jitter, v, s=12, color=colour, alpha=0.75, edgecolor="none",
                   zorder=2)
        if len(v):
            _box(ax, i, v)
            _half_violin(ax, i, v, colour)
        ax.annotate(f"n={len(v)}", (i, 0.0), xycoords=("data", "axes fraction"),
                    xytext=(0, 3), textcoords="offset points", ha="center", fontsize=8)
    ax.axhline(0, color="#777777", linewidth=0.8, linestyle="--", zorder=1)
    ax.set_xticks(range(len(panel.groups)), [name for name, _ in panel.groups])
    ax.set_xlim(-0.6, len(panel.groups) - 0.35)
    ax.set_title(panel.title, fontsize=10)
    ax.set_ylabel(panel.ylabel)
    ax.grid(axis="y", alpha=0.3)


def raincloud(panels: Sequence[RaincloudPanel], out: str | os.PathLike, title: str,
              seed: int = 0) -> None:
    """Distributions of paired unit-level effects per comparator, one panel per endpoint."""
    rng = np.random.default_rng(seed)
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.8), squeeze=False)
    for ax, panel in zip(axes[0], panels, strict=True):
        _raincloud_panel(ax, panel, rng)
    fig.suptitle(title)
    fig.tight_layout()
    save_png(fig, out)


# ------------------------------------------------------------------------------- Exp.7


MARKERS = ("o", "s", "D", "^", "v", "P", "X", "*", "<", ">", "h", "p")


def time_vs_ratio(points: pd.DataFrame, out: str | os.PathLike, title: str) -> None:
    """Per family panel: each algorithm's mean time (log x) against its mean reference ratio.

    ``points`` columns: family, algorithm (display name), time_s, ratio.
    """
    families = list(dict.fromkeys(points["family"]))
    algorithms = list(dict.fromkeys(points["algorithm"]))
    cmap = plt.get_cmap("tab20")
    fig, axes = plt.subplots(1, max(len(families), 1), figsize=(4.4 * max(len(families), 1), 3.8),
                             squeeze=False, sharex=True, sharey=True)
    for ax, fam in zip(axes[0], families, strict=False):
        sub = points[points["family"] == fam]
        for j, alg in enumerate(algorithms):
            row = sub[sub["algorithm"] == alg]
            ok = row[np.isfinite(row["time_s"]) & np.isfinite(row["ratio"]) & (row["time_s"] > 0)]
            ax.scatter(ok["time_s"], ok["ratio"], s=55, marker=MARKERS[j % len(MARKERS)],
                       color=cmap(j % 20), edgecolor=EDGE_COLOUR, label=alg, zorder=3)
            for x, y in zip(ok["time_s"], ok["ratio"], strict=True):
                ax.annotate(alg, (x, y), xytext=(4, 3), textcoords="offset points", fontsize=7)
        ax.set_xscale("log")
        ax.set_title(str(fam), fontsize=10)
        ax.set_xlabel("mean planning time (s, log scale)")
        ax.grid(alpha=0.3, which="both")
    axes[0][0].set_ylabel("mean A*-reference ratio")
    handles, labels = [], []
    for ax in axes[0]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False)
    fig.suptitle(title)
    fig.tight_layout()
    save_png(fig, out)
