"""Shared pieces of the development-campaign analyses (Exp.1-6, 8): units, summaries, tests.

Definitions: spec experiments.md sections 2 and 5 ("Development"). A unit is a mission within
its exact condition (``stats.UNIT_KEYS``). Per unit and algorithm the seeds are aggregated
first: success = the mean over seeds (a missing seed counts as a failure in the percentages),
robust = all configured seeds validated, continuous endpoints = the mean over the seeds with a
finite value (``Measure`` says whether only validated seeds count and whether every seed must
have one, as path quality requires). Paired comparisons of MIRA-PRM (or another reference)
against each baseline use the missions finite for both: two-sided Wilcoxon signed-rank
(primary), paired t (sensitivity), a paired mission bootstrap percentile CI of the mean
difference, and Holm within each experiment x endpoint family (all baseline contrasts of one
endpoint, pooled across conditions). Differences are reference - baseline, as the paper
reports them (e.g. +30.50 pp success, -0.03963 ratio).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.ticker import NullFormatter

from mira.analysis import figures
from mira.analysis import inference as I
from mira.analysis import stats as S
from mira.analysis import verdict as V
from mira.analysis.settings import Settings, check_columns, ordered
from mira.analysis.tables import Coverage, Table
from mira.errors import InputError
from mira.records import schema as R
from mira.studies.paper import published_dev as paper_dev

BASE_REQUIRED = R.columns("condition", "map_id", "mission_id", "algorithm", "seed", "validated")
"""Record columns every development analysis needs."""


# ------------------------------------------------------------------------------- measures


@dataclass(frozen=True)
class Measure:
    """A continuous unit endpoint: its name, record column and seed-aggregation rule."""

    name: str
    column: str
    validated_only: bool = False
    complete_seeds: bool = False
    """Unit value only when every configured seed has a finite value (path quality)."""


TIME = Measure("time_s", "wall_time_s", validated_only=True)
RATIO = Measure("ratio", "ref_ratio", validated_only=True, complete_seeds=True)
NODES = Measure("nodes_added", "nodes_added")
CHECKS = Measure("collision_checks", "collision_checks")
STANDARD_MEASURES = (TIME, RATIO, NODES, CHECKS)
"""Exp.1/3/4/6/8: mean time (validated seeds), complete-seed ratio, nodes added, checks."""

MEASURE_NOTES = (
    "success: validated runs of units x k seeds (a missing seed is a failure); robust: all k "
    "seeds of a mission validated",
    "time_s: per-mission mean wall time of the validated seeds, averaged over missions with one",
    "ratio: mean A*-reference ratio over the missions whose seeds all validated (ratio_units)",
    "nodes_added, collision_checks: per-mission means over all seeds, averaged over missions",
)


@dataclass(frozen=True)
class Endpoint:
    """A paired endpoint: its key, display label, unit column, scale (100 for pp) and which
    direction is better (it names the method a CI above 0 favours)."""

    key: str
    label: str
    column: str
    scale: float = 1.0
    higher_is_better: bool = False


SUCCESS_EP = Endpoint("success", "success (pp)", "success", 100.0, higher_is_better=True)
TIME_EP = Endpoint("time", "time (s)", "time_s")
RATIO_EP = Endpoint("ratio", "reference ratio", "ratio")
NODES_EP = Endpoint("nodes_added", "nodes added", "nodes_added")
CHECKS_EP = Endpoint("collision_checks", "collision checks", "collision_checks")


# ------------------------------------------------------------------------------- units


def measure_values(frame: pd.DataFrame, measure: Measure) -> pd.Series:
    """The record values of a measure as floats (NaN where the column is absent)."""
    if measure.column not in frame.columns:
        return pd.Series(np.nan, index=frame.index, dtype=float)
    return pd.to_numeric(frame[measure.column], errors="coerce").astype(float)


def unit_table(frame: pd.DataFrame, settings: Settings,
               measures: Sequence[Measure]) -> pd.DataFrame:
    """Per unit and algorithm: n_seeds, n_success, success, robust, k and each measure."""
    robust = S.robust_success(frame, protocol_k=settings.protocol_k)
    out = robust.table
    keys = [*S.unit_keys_of(frame), S.METHOD]
    for m in measures:
        mean = S.unit_mean(frame.assign(_v=measure_values(frame, m)), "_v",
                           validated_only=m.validated_only)
        if m.complete_seeds:
            mean.loc[mean["n_finite"] < robust.k, "_v"] = np.nan
        out = out.merge(mean[[*keys, "_v"]].rename(columns={"_v": m.name}), on=keys,
                        how="left")
    out["k"] = robust.k
    return out


def summarize(units: pd.DataFrame, measures: Sequence[Measure],
              by: Sequence[str] = ("condition", S.METHOD)) -> pd.DataFrame:
    """Per group: units, runs, successes, success %, robust %, measure means (+ ratio units)."""
    rows = []
    for key, g in units.groupby(list(by), sort=False, dropna=False):
        k = int(g["k"].iloc[0])
        row = dict(zip(by, key if isinstance(key, tuple) else (key,), strict=True))
        row.update(units=len(g), runs=int(g["n_seeds"].sum()),
                   successes=int(g["n_success"].sum()),
                   success_pct=100 * g["n_success"].sum() / (len(g) * k),
                   robust_pct=100 * g["robust"].mean())
        for m in measures:
            values = g[m.name].dropna()
            row[m.name] = values.mean() if len(values) else np.nan
            if m.complete_seeds:
                row[f"{m.name}_units"] = len(values)
        rows.append(row)
    return pd.DataFrame(rows)


def sort_by(frame: pd.DataFrame, orders: Mapping[str, Sequence[str]]) -> pd.DataFrame:
    """Rows sorted by the given value order of each column (first column first)."""
    cols = [c for c in orders if c in frame.columns]
    if not cols or frame.empty:
        return frame.reset_index(drop=True)

    def rank(s: pd.Series) -> pd.Series:
        table = {v: i for i, v in enumerate(orders[s.name])}
        return s.map(lambda v: table.get(v, len(table)))

    return frame.sort_values(cols, key=rank, kind="stable").reset_index(drop=True)


def level_number(label: str) -> float:
    """The numeric level at the end of a condition label (``targets-4`` -> 4.0), else NaN."""
    hit = re.search(r"(\d+(?:\.\d+)?)\s*$", str(label))
    return float(hit.group(1)) if hit else float("nan")


def condition_order(names: Iterable[str], design: Sequence[str]) -> list[str]:
    """Conditions present: the design's in its order, then the rest by level, then name."""
    names = set(names)
    lead = [c for c in design if c in names]
    rest = sorted(names - set(lead), key=lambda c: (level_number(c), str(c)))
    return lead + rest


def absent_note(present: Iterable[str], expected: Sequence[str], what: str) -> list[str]:
    """A note naming the design's entries missing from the records (empty when none)."""
    have = set(present)
    missing = [e for e in expected if e not in have]
    if not missing:
        return []
    return [f"{what} of the full design absent from these records (not analysed): "
            + ", ".join(missing)]


def seeds_note(units: pd.DataFrame, settings: Settings) -> str:
    """The seed count the robust endpoint was judged on."""
    k = int(units["k"].iloc[0]) if len(units) else 0
    text = f"k = {k} seeds per mission (robust = {k}/{k})"
    if settings.protocol_k is not None and settings.protocol_k != k:
        text += f"; the protocol prescribed {settings.protocol_k}"
    return text


# ------------------------------------------------------------------------------- prepared


@dataclass(frozen=True)
class Prepared:
    """An experiment's records, unit table, summary, coverage and the orders used."""

    records: pd.DataFrame
    units: pd.DataFrame
    summary: pd.DataFrame
    coverage: Coverage
    conditions: list[str]
    algorithms: list[str]


def prepare(records: pd.DataFrame, settings: Settings, conditions: Sequence[str],
            algorithms: Sequence[str], measures: Sequence[Measure] = STANDARD_MEASURES,
            coverage: Coverage | None = None) -> Prepared:
    """Unit table and per condition x algorithm summary, in design order."""
    if records.empty:
        raise InputError("no records to analyse")
    conds = condition_order(records["condition"].astype(str), conditions)
    algs = ordered(records[S.METHOD].astype(str), algorithms)
    units = unit_table(records, settings, measures)
    orders = {"condition": conds, S.METHOD: algs}
    summ = sort_by(summarize(units, measures), orders)
    cover = coverage if coverage is not None else settings.counter.coverage(records)
    return Prepared(records, units, summ, cover, conds, algs)


def design_notes(prep: Prepared, settings: Settings, conditions: Sequence[str],
                 algorithms: Sequence[str]) -> list[str]:
    """Coverage, seeds and absent conditions / algorithms."""
    return [prep.coverage.note(), seeds_note(prep.units, settings),
            *absent_note(prep.conditions, conditions, "conditions"),
            *absent_note(prep.algorithms, algorithms, "algorithms")]


# ------------------------------------------------------------------------------- paired tests


PAIR_COLUMNS = ["endpoint", "condition", "baseline", "n", "mira_mean", "baseline_mean", "diff",
                "relative_pct", "ci_low", "ci_high", "p_wilcoxon", "p_wilcoxon_holm", "p_t",
                "p_t_holm", "interpretation"]


def paired_values(units: pd.DataFrame, ep: Endpoint, baseline: str,
                  mira: str) -> tuple[np.ndarray, np.ndarray]:
    """Mission-level (reference, baseline) values of an endpoint, missions finite for both."""
    pairs = S.pair_methods(units, ep.column, baseline, mira)
    return ep.scale * pairs["mira"].to_numpy(float), ep.scale * pairs["baseline"].to_numpy(float)


def relative_pct(x: np.ndarray, y: np.ndarray) -> float:
    """``100 (mean x - mean y) / mean y`` (NaN when undefined)."""
    if len(x) == 0:
        return float("nan")
    my = float(np.mean(y))
    return float("nan") if my == 0 else 100 * (float(np.mean(x)) - my) / my


def paired_row(units: pd.DataFrame, ep: Endpoint, condition: str, baseline: str, mira: str,
               settings: Settings) -> dict:
    """One contrast before Holm: means, difference, CI, Wilcoxon and paired-t p."""
    x, y = paired_values(units, ep, baseline, mira)
    wil, tt = I.wilcoxon_test(x, y), I.paired_t_test(x, y)
    ci = I.paired_bootstrap_ci(x, y, settings.resamples, settings.seed)
    return {"endpoint": ep.key, "condition": condition, "baseline": baseline, "n": len(x),
            "mira_mean": float(np.mean(x)) if len(x) else np.nan,
            "baseline_mean": float(np.mean(y)) if len(y) else np.nan,
            "diff": ci.estimate, "relative_pct": relative_pct(x, y), "ci_low": ci.low,
            "ci_high": ci.high, "p_wilcoxon": wil.p_value, "p_wilcoxon_holm": np.nan,
            "p_t": tt.p_value, "p_t_holm": np.nan, "interpretation": None}


def pairwise(units: pd.DataFrame, endpoints: Sequence[Endpoint], conditions: Sequence[str],
             baselines: Sequence[str], settings: Settings,
             mira: str = S.MIRA) -> pd.DataFrame:
    """Every (endpoint, condition, baseline) contrast; Holm within each endpoint's family."""
    blocks = []
    for ep in endpoints:
        rows = []
        for cond in conditions:
            sub = units[units["condition"] == cond]
            present = set(sub[S.METHOD])
            if mira not in present:
                continue
            rows += [paired_row(sub, ep, cond, b, mira, settings) for b in baselines
                     if b in present and b != mira]
        block = pd.DataFrame(rows, columns=PAIR_COLUMNS)
        block["p_wilcoxon_holm"] = I.holm(block["p_wilcoxon"].to_numpy(float))
        block["p_t_holm"] = I.holm(block["p_t"].to_numpy(float))
        block["interpretation"] = [interpretation(r, ep, mira) for r in block.itertuples()]
        blocks.append(block)
    return pd.concat(blocks, ignore_index=True) if blocks else pd.DataFrame(columns=PAIR_COLUMNS)


def interpretation(row: tuple, ep: Endpoint, mira: str) -> str:
    """The verdict of one pairwise row (``verdict.verdict``) from its Wilcoxon Holm p and CI.

    ``diff`` is reference - baseline, so a CI above 0 favours the reference when higher is
    better for the endpoint and the baseline otherwise.
    """
    ref, base = paper_dev.label(mira), paper_dev.label(row.baseline)
    positive, negative = (ref, base) if ep.higher_is_better else (base, ref)
    return V.verdict(row.ci_low, row.ci_high, row.p_wilcoxon_holm, int(row.n), int(row.n),
                     V.WILCOXON, positive, negative, unit=V.WILCOXON.item)


PAIR_FORMATS = {"mira_mean": ".5g", "baseline_mean": ".5g", "diff": ".5g",
                "relative_pct": ".2f", "ci_low": ".5g", "ci_high": ".5g", "p_wilcoxon": ".3g",
                "p_wilcoxon_holm": ".3g", "p_t": ".3g", "p_t_holm": ".3g"}


def pairwise_notes(settings: Settings, reference: str = "MIRA-PRM") -> list[str]:
    """What the pairwise columns mean."""
    return [f"diff = mean over missions of {reference} - baseline (success in pp); "
            f"relative_pct = 100 (mean {reference} - mean baseline) / mean baseline",
            "missions finite for both (ratio: all seeds validated for both)",
            f"95% CI: paired mission bootstrap (percentile), {settings.resamples} resamples, "
            f"seed {settings.seed}",
            "p_wilcoxon: two-sided Wilcoxon signed-rank (zero_method wilcox; all-zero "
            "differences give 1); p_t: paired t (sensitivity); *_holm: Holm within each "
            "endpoint across all its baseline x condition contrasts",
            V.rule_note("p_wilcoxon_holm", V.WILCOXON, unit=V.WILCOXON.item)]


def pairwise_table(name: str, title: str, frame: pd.DataFrame, endpoints: Sequence[Endpoint],
                   notes: Sequence[str]) -> Table:
    """The pairwise frame with display labels."""
    labels = {ep.key: ep.label for ep in endpoints}
    shown = frame.assign(endpoint=frame["endpoint"].map(lambda k: labels.get(k, k)),
                         baseline=frame["baseline"].map(paper_dev.label))
    return Table(name, title, shown, tuple(notes), PAIR_FORMATS)


# ------------------------------------------------------------------------------- tables

SUMMARY_FORMATS = {"success_pct": ".2f", "robust_pct": ".2f", "time_s": ".5f", "ratio": ".5f",
                   "nodes_added": ".2f", "collision_checks": ".1f"}


def summary_table(name: str, title: str, summary: pd.DataFrame, columns: Sequence[str],
                  notes: Sequence[str], formats: Mapping[str, str] | None = None) -> Table:
    """Chosen summary columns with the algorithm shown by its paper name."""
    shown = summary[[c for c in columns if c in summary.columns]].copy()
    if S.METHOD in shown.columns:
        shown[S.METHOD] = shown[S.METHOD].map(paper_dev.label)
    return Table(name, title, shown.reset_index(drop=True), tuple(notes),
                 {**SUMMARY_FORMATS, **(formats or {})})


def resolve(h: paper_dev.Headline, frames: Mapping[str, pd.DataFrame]) -> float:
    """Our value of a paper headline (NaN when the records do not have it)."""
    sub = frames.get(h.frame)
    if sub is None or h.column not in sub.columns:
        return float("nan")
    for col, want in h.where.items():
        if col not in sub.columns:
            return float("nan")
        sub = sub[sub[col].isin(want) if isinstance(want, tuple) else sub[col] == want]
    values = pd.to_numeric(sub[h.column], errors="coerce").dropna().to_numpy(float)
    return reduce_values(values, h.reduce)


def reduce_values(values: np.ndarray, how: str) -> float:
    """only / min / max / mean / growth_pct of the matching values (NaN when undefined)."""
    if len(values) == 0:
        return float("nan")
    if how == "only":
        return float(values[0]) if len(values) == 1 else float("nan")
    if how == "growth_pct":
        ok = len(values) == 2 and values[0] != 0
        return 100 * (values[1] - values[0]) / values[0] if ok else float("nan")
    return float({"min": np.min, "max": np.max, "mean": np.mean}[how](values))


def paper_table(experiment: str, headlines: Sequence[paper_dev.Headline],
                frames: Mapping[str, pd.DataFrame], coverage: Coverage,
                extra: Sequence[str] = ()) -> Table:
    """The paper's headline numbers beside ours (difference = ours - paper)."""
    rows = []
    for h in headlines:
        ours = resolve(h, frames)
        rows.append({"item": h.item, "algorithm": h.who, "scope": h.scope, "paper": h.value,
                     "ours": ours, "difference": ours - h.value})
    notes = (coverage.note(), f"paper: spec experiments.md section 3 ({experiment}); "
                              "difference = ours - paper; n/a = not in these records", *extra)
    return Table("paper_vs_ours", f"{experiment} headline numbers: paper vs this rerun",
                 pd.DataFrame(rows, columns=["item", "algorithm", "scope", "paper", "ours",
                                             "difference"]),
                 notes, {"paper": ".5g", "ours": ".5g", "difference": ".4g"})


# ------------------------------------------------------------------------------- figures


@dataclass(frozen=True)
class LinePanel:
    """One panel of a line figure: named (x, y) series."""

    title: str
    xlabel: str
    ylabel: str
    series: Sequence[tuple[str, np.ndarray, np.ndarray]]
    logx: bool = False
    logy: bool = False


def _line_panel(ax: plt.Axes, panel: LinePanel) -> None:
    """Markers joined by lines, one series per algorithm."""
    cmap = plt.get_cmap("tab10")
    for j, (name, x, y) in enumerate(panel.series):
        ok = np.isfinite(x) & np.isfinite(y)
        if panel.logy:
            ok &= y > 0
        ax.plot(x[ok], y[ok], marker=figures.MARKERS[j % len(figures.MARKERS)],
                color=cmap(j % 10), markeredgecolor=figures.EDGE_COLOUR, markersize=5,
                linewidth=1.4, label=name)
    if panel.logx:
        ax.set_xscale("log")
    if panel.logy:
        ax.set_yscale("log")
    _level_ticks(ax, panel)
    ax.set_title(panel.title, fontsize=10)
    ax.set_xlabel(panel.xlabel)
    ax.set_ylabel(panel.ylabel)
    ax.grid(alpha=0.3, which="both")


def _level_ticks(ax: plt.Axes, panel: LinePanel, most: int = 12) -> None:
    """Ticks at the levels themselves when there are only a few (no minor labels)."""
    xs = sorted({float(v) for _, x, _ in panel.series for v in x if np.isfinite(v)})
    if 0 < len(xs) <= most and (not panel.logx or xs[0] > 0):
        ax.set_xticks(xs, [f"{v:g}" for v in xs])
        ax.xaxis.set_minor_formatter(NullFormatter())


def line_figure(panels: Sequence[LinePanel], out: Path, title: str,
                columns: int | None = None) -> Path:
    """Write line panels (one row, or rows of `columns`) with one shared legend; the path."""
    ncols = min(columns or len(panels), len(panels))
    nrows = -(-len(panels) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.8 * ncols, 3.8 * nrows), squeeze=False)
    flat = axes.reshape(-1)
    for ax, panel in zip(flat, panels, strict=False):
        _line_panel(ax, panel)
    for ax in flat[len(panels):]:
        ax.set_visible(False)
    handles, labels = flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="center left", bbox_to_anchor=(1.0, 0.5), frameon=False)
    fig.suptitle(title)
    fig.tight_layout()
    figures.save_png(fig, out)
    return out


def series_by_algorithm(frame: pd.DataFrame, x: str, y: str,
                        algorithms: Sequence[str]) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Per algorithm (in order): its rows' (x, y) sorted by x, named by the paper's label."""
    out = []
    for alg in algorithms:
        sub = frame[frame[S.METHOD] == alg].sort_values(x, kind="stable")
        if len(sub):
            out.append((paper_dev.label(alg), sub[x].to_numpy(float), sub[y].to_numpy(float)))
    return out


def require(records: pd.DataFrame, extra: Iterable[str] = ()) -> None:
    """InputError unless the records carry the base and the ``extra`` columns."""
    check_columns(records, (*BASE_REQUIRED, *extra))
