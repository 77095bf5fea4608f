"""Exp.9 (frozen holdout) analysis: Tables 3 and 4, resource compliance, clearance, figures.

Definitions: spec experiments.md sections 4-5 ("Frozen"). Everything statistical goes through
``mira.analysis.stats`` and ``mira.analysis.inference``; this module selects records, pairs
units and lays out the tables.
Table 3, Table 4 and the clearance table use the ``core`` condition; the resource table uses
every record with a node ceiling (the 120 row comes from ``core``).

Bootstrap: every contrast uses the same RNG seed and the same map roster (all maps of the core
records, by family), so all intervals are drawn from the same map resamples (common random
numbers); a map without an included unit adds nothing to a resample.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from mira.analysis import figures
from mira.analysis import inference as I
from mira.analysis import stats as S
from mira.analysis import verdict as V
from mira.analysis.settings import Settings, check_columns, ordered
from mira.analysis.tables import Coverage, Table
from mira.errors import InputError
from mira.records import schema as R
from mira.studies.paper import published as paper

CORE = "core"
"""The condition of the 576 core runs."""

PAR2 = "par2_s"
"""The PAR-2 column: the record's stored score (util.protocol.par2 with the protocol's factor)."""

PP, RATIO = "pp", "ratio"
"""Effect kinds: a difference of proportions (pp) or a relative effect (ratio of means, %)."""

REQUIRED = R.columns("condition", "family", "map_id", "mission_id", "algorithm", "seed",
                     "validated", "wall_time_s", "par2_s", "path_length")


@dataclass(frozen=True)
class Endpoint:
    """One Table 4 endpoint: its label, effect kind and the paired unit tables per baseline."""

    name: str
    paper_key: str
    kind: str
    pairs: Mapping[str, pd.DataFrame]


# ------------------------------------------------------------------------------- selection


def select_core(frame: pd.DataFrame) -> pd.DataFrame:
    """The core-condition rows."""
    return frame[frame["condition"] == CORE]


def select_ceiling(frame: pd.DataFrame) -> pd.DataFrame:
    """The rows with a node ceiling (the ceiling-bound algorithms)."""
    return frame[frame["node_ceiling"].notna()]


def core_records(records: pd.DataFrame, settings: Settings) -> pd.DataFrame:
    """The core records; InputError if there are none."""
    core = select_core(records)
    if core.empty:
        raise InputError(f"no records of condition '{CORE}' to analyse")
    if S.MIRA not in set(core["algorithm"]):
        raise InputError(f"no {S.MIRA} records in condition '{CORE}'")
    return core


def algorithms_of(frame: pd.DataFrame) -> list[str]:
    """Algorithms of a frame, MIRA and the Exp.9 baselines first."""
    return ordered(frame["algorithm"], [S.MIRA, *paper.EXP9_BASELINES])


def baselines_of(frame: pd.DataFrame) -> list[str]:
    """Every algorithm other than MIRA-PRM, in Table 4 order."""
    return [a for a in algorithms_of(frame) if a != S.MIRA]


def roster_of(frame: pd.DataFrame) -> dict[str, str]:
    """Map -> family over the frame (the bootstrap strata)."""
    pairs = frame[["map_id", "family"]].drop_duplicates()
    return dict(zip(pairs["map_id"], pairs["family"], strict=True))


# ------------------------------------------------------------------------------- Table 3


def fraction(k: int, n: int) -> str:
    """``k/n (pct%)``."""
    return f"{k}/{n} ({100 * k / n:.2f}%)" if n else f"{k}/0"


def success_counts(robust: S.RobustSuccess) -> pd.DataFrame:
    """Per family and algorithm: units, validated seeds, robust units (missing seed = failure)."""
    out = robust.table.groupby(["family", "algorithm"], sort=True).agg(
        units=("n_seeds", "size"), successes=("n_success", "sum"), robust=("robust", "sum"))
    out["runs"] = out["units"] * robust.k
    return out.astype(int).reset_index()


def table3(core: pd.DataFrame, robust: S.RobustSuccess, coverage: Coverage) -> Table:
    """Validated seed-level successes per family x algorithm, totals and observed robust."""
    counts = success_counts(robust)
    algs = algorithms_of(core)
    fams = ordered(counts["family"], paper.EXP9_FAMILIES)
    rows = []
    for fam in fams:
        sub = counts[counts["family"] == fam].set_index("algorithm")
        rows.append([paper.FAMILY_LABELS.get(fam, fam),
                     *(_count_cell(sub, a, "successes", "runs") for a in algs)])
    total = counts.groupby("algorithm").sum(numeric_only=True)
    rows.append(["Total", *(_count_cell(total, a, "successes", "runs") for a in algs)])
    rows.append([f"Observed robust {robust.label}",
                 *(_count_cell(total, a, "robust", "units") for a in algs)])
    frame = pd.DataFrame(rows, columns=["family", *(paper.label(a) for a in algs)])
    notes = [coverage.note(),
             f"cells: validated runs of units x {robust.k} seeds; a missing seed counts as a "
             "failure",
             _robust_note(robust)]
    return Table("table3_topology_success", "Validated seed-level success by topology",
                 frame, tuple(notes))


def _count_cell(table: pd.DataFrame, alg: str, num: str, den: str) -> str:
    """``k/n (pct%)`` of one algorithm's row, n/a when it has none."""
    if alg not in table.index:
        return "n/a"
    return fraction(int(table.loc[alg, num]), int(table.loc[alg, den]))


def _robust_note(robust: S.RobustSuccess) -> str:
    """What the robust endpoint is, and whether the protocol's k/k is testable."""
    text = f"observed robust = all {robust.k} observed seeds validated"
    if robust.differs_from_protocol:
        text += (f"; the protocol prescribed {robust.protocol_k} seeds, so its "
                 f"{robust.protocol_k}/{robust.protocol_k} endpoint is not testable")
    return text


# ------------------------------------------------------------------------------- Table 4


def endpoints(core: pd.DataFrame, robust: S.RobustSuccess) -> list[Endpoint]:
    """The five Table 4 endpoints with their paired unit tables per baseline."""
    seed_tab = S.seed_success(core)
    par2_tab = S.unit_mean(core, PAR2)
    bases = baselines_of(core)

    def paired(table: pd.DataFrame, column: str) -> dict[str, pd.DataFrame]:
        return {b: S.pair_methods(table, column, b) for b in bases}

    def common(column: str) -> dict[str, pd.DataFrame]:
        return {b: S.common_success_pairs(core, b, column) for b in bases}

    return [
        Endpoint(paper.ENDPOINT_SUCCESS, paper.ENDPOINT_SUCCESS, PP, paired(seed_tab, "success")),
        Endpoint(f"observed robust {robust.label} (pp)", paper.ENDPOINT_ROBUST, PP,
                 paired(robust.table, "robust")),
        Endpoint(paper.ENDPOINT_TIME, paper.ENDPOINT_TIME, RATIO, common("wall_time_s")),
        Endpoint(paper.ENDPOINT_PAR2, paper.ENDPOINT_PAR2, RATIO, paired(par2_tab, PAR2)),
        Endpoint(paper.ENDPOINT_LENGTH, paper.ENDPOINT_LENGTH, RATIO, common("path_length")),
    ]


def unit_differences(pairs: pd.DataFrame, kind: str) -> np.ndarray:
    """Unit-level paired differences favouring MIRA: proportions MIRA - b, else b - MIRA."""
    return S.advantage(pairs, lower_is_better=(kind == RATIO))


def unit_relative_effects(pairs: pd.DataFrame) -> np.ndarray:
    """Per unit ``100 (b - MIRA) / b`` (the raincloud's path-length effects)."""
    b = pairs["baseline"].to_numpy(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return 100 * (b - pairs["mira"].to_numpy(float)) / b


def point_effect(pairs: pd.DataFrame, kind: str) -> float:
    """The Table 4 estimate: a difference in pp, or the relative effect (ratio of means)."""
    if kind == PP:
        return S.difference_pp(pairs["mira"], pairs["baseline"])
    return S.relative_effect(pairs["baseline"], pairs["mira"])


def bootstrap_ci(pairs: pd.DataFrame, kind: str, settings: Settings,
                 roster: Mapping[str, str]) -> I.BootstrapCI:
    """Topology-stratified map-cluster bootstrap CI of the endpoint's estimator."""
    if kind == PP:
        values, est = 100 * pairs[["mira", "baseline"]].to_numpy(float), "diff"
    else:
        values, est = pairs[["baseline", "mira"]].to_numpy(float), "ratio_effect"
    return I.cluster_bootstrap(values, pairs["map_id"].to_numpy(object),
                               pairs["family"].to_numpy(object), est, settings.resamples,
                               settings.seed, roster)


def contrast_row(endpoint: Endpoint, baseline: str, settings: Settings,
                 roster: Mapping[str, str]) -> dict:
    """One Table 4 row before Holm: effect, CI, raw sign-flip p, units and maps."""
    pairs = endpoint.pairs[baseline]
    row = {"endpoint": endpoint.name, "baseline": paper.label(baseline), "effect": np.nan,
           "ci_low": np.nan, "ci_high": np.nan, "p_raw": np.nan, "p_holm": np.nan,
           "n_units": len(pairs), "n_maps": 0}
    if pairs.empty:
        return row
    ci = bootstrap_ci(pairs, endpoint.kind, settings, roster)
    test = I.sign_flip_units(unit_differences(pairs, endpoint.kind), pairs["map_id"],
                             rng=settings.seed)
    row.update(effect=point_effect(pairs, endpoint.kind), ci_low=ci.low, ci_high=ci.high,
               p_raw=test.p_value if test.n_maps else np.nan, n_maps=test.n_maps)
    return row


def effects_frame(eps: list[Endpoint], settings: Settings, roster: Mapping[str, str],
                  mira_label: str | None = None) -> pd.DataFrame:
    """All Table 4 rows, Holm-adjusted within each endpoint across its baselines, with the
    interpretation of each row (``verdict.verdict``; ``mira_label`` names MIRA-PRM in it)."""
    blocks = []
    for ep in eps:
        block = pd.DataFrame([contrast_row(ep, b, settings, roster) for b in ep.pairs])
        block["p_holm"] = I.holm(block["p_raw"].to_numpy(float))
        blocks.append(block)
    out = pd.concat(blocks, ignore_index=True)
    mira = mira_label or paper.label(S.MIRA)
    out["interpretation"] = [
        V.verdict(r.ci_low, r.ci_high, r.p_holm, int(r.n_units), int(r.n_maps), V.SIGN_FLIP,
                  positive=mira, negative=r.baseline)
        for r in out.itertuples(index=False)]
    return out


def table4(effects: pd.DataFrame, settings: Settings, coverage: Coverage,
           robust: S.RobustSuccess) -> Table:
    """Pairwise effects of MIRA-PRM against each baseline (positive favours MIRA-PRM)."""
    notes = (coverage.note(),
             "effects: success in percentage points (MIRA - baseline); time, PAR-2 and path "
             "length as 100 (mean_b - mean_MIRA) / mean_b over the included units (ratio of "
             "means); positive favours MIRA-PRM",
             "time and path length: exact seed pairing on common successes, per-unit medians; "
             "PAR-2 and success: every unit and seed",
             f"95% CI: topology-stratified map-cluster percentile bootstrap, "
             f"{settings.resamples} resamples, seed {settings.seed}",
             "p_raw: two-sided map-level sign-flip test (exact over maps with a defined "
             "effect); p_holm: Holm within each endpoint across the baselines",
             V.rule_note("p_holm", V.SIGN_FLIP),
             _robust_note(robust))
    formats = {"effect": ".2f", "ci_low": ".2f", "ci_high": ".2f", "p_raw": ".4f",
               "p_holm": ".4f"}
    return Table("table4_pairwise_effects", "Pairwise effects from the frozen holdout",
                 effects, notes, formats)


# ------------------------------------------------------------------------------- resource


def resource_table(records: pd.DataFrame, coverage: Coverage) -> Table:
    """Per node ceiling and algorithm: runs, validated, max resident nodes, violations."""
    bound = select_ceiling(records)
    rows = []
    for (ceiling, alg), g in bound.groupby(["node_ceiling", "algorithm"], sort=True):
        resident = g["nodes_resident_max"].astype(float)
        rows.append({"node_ceiling": int(ceiling), "algorithm": paper.label(alg),
                     "conditions": ", ".join(sorted(set(g["condition"]))), "runs": len(g),
                     "validated": int(g["validated"].astype(bool).sum()),
                     "max_nodes_resident": resident.max(),
                     "violations": int((resident > float(ceiling)).sum()),
                     "counter_missing": int(resident.isna().sum())})
    frame = pd.DataFrame(rows, columns=["node_ceiling", "algorithm", "conditions", "runs",
                                        "validated", "max_nodes_resident", "violations",
                                        "counter_missing"])
    exempt = sorted(set(records["algorithm"]) - set(bound["algorithm"]))
    notes = [coverage.note(), "violation: nodes_resident_max > node_ceiling"]
    if exempt:
        notes.append("no ceiling (exempt): " + ", ".join(paper.label(a) for a in exempt))
    return Table("resource_compliance", "Resident-node compliance per ceiling", frame,
                 tuple(notes), {"max_nodes_resident": ".0f"})


# ------------------------------------------------------------------------------- clearance


def clearance_row(core: pd.DataFrame, baseline: str, settings: Settings,
                  roster: Mapping[str, str]) -> dict:
    """Median clearance difference and the q10 non-inferiority verdict for one baseline."""
    pairs = S.common_success_pairs(core, baseline, "min_clearance")
    row = {"baseline": paper.label(baseline), "n_units": len(pairs), "median_diff": np.nan,
           "q10_diff": np.nan, "ci_low": np.nan, "ci_high": np.nan,
           "margin": I.CLEARANCE_MARGIN, "verdict": "not estimable"}
    if pairs.empty:
        return row
    ni = I.clearance_noninferiority(pairs["mira"], pairs["baseline"], pairs["map_id"],
                                    pairs["family"], n_resamples=settings.resamples,
                                    rng=settings.seed, roster=roster)
    row.update(median_diff=float(np.median(S.advantage(pairs, lower_is_better=False))),
               q10_diff=ni.ci.estimate, ci_low=ni.ci.low, ci_high=ni.ci.high,
               verdict="non-inferior" if ni.noninferior else "non-inferiority not shown")
    return row


def clearance_table(core: pd.DataFrame, settings: Settings, roster: Mapping[str, str],
                    coverage: Coverage) -> Table:
    """Minimum-clearance differences (MIRA - baseline, cells) and non-inferiority."""
    frame = pd.DataFrame([clearance_row(core, b, settings, roster) for b in baselines_of(core)])
    notes = (coverage.note(),
             "unit value: median minimum clearance over the common-success seeds; median_diff "
             "= median over units of MIRA - baseline",
             f"non-inferior when the lower 95% bound of q10(MIRA) - q10(baseline) >= "
             f"{I.CLEARANCE_MARGIN} cells (map-cluster bootstrap, {settings.resamples} "
             f"resamples, seed {settings.seed})")
    formats = {k: ".3f" for k in ("median_diff", "q10_diff", "ci_low", "ci_high")}
    return Table("clearance", "Minimum-clearance non-inferiority", frame, notes,
                 {**formats, "margin": ".1f"})


# ------------------------------------------------------------------------------- paper vs ours


def mean_par2(core: pd.DataFrame) -> dict[str, float]:
    """Mean PAR-2 per algorithm over units (seed means first)."""
    per_unit = S.unit_mean(core, PAR2)
    return per_unit.groupby("algorithm")[PAR2].mean().to_dict()


def _comparison(section: str, item: str, who: str, ours_value: float, paper_value: float,
                ) -> dict:
    return {"section": section, "item": item, "algorithm": paper.label(who),
            "paper": float(paper_value), "ours": float(ours_value),
            "difference": float(ours_value) - float(paper_value)}


def headline_rows(core: pd.DataFrame, robust: S.RobustSuccess) -> list[dict]:
    """Per-family and total successes, robust counts and mean PAR-2 beside the paper's."""
    counts = success_counts(robust).set_index(["family", "algorithm"])
    total = counts.groupby(level="algorithm").sum()
    par2 = mean_par2(core)
    rows = []
    for fam, by_alg in paper.EXP9_SUCCESS_BY_FAMILY.items():
        for alg, value in by_alg.items():
            ours = counts["successes"].get((fam, alg), np.nan)
            rows.append(_comparison("Table 3", f"successes ({fam}, of 48)", alg, ours, value))
    for alg, value in paper.EXP9_SUCCESS_TOTAL.items():
        ours = total["successes"].get(alg, np.nan)
        rows.append(_comparison("Table 3", "successes (total, of 144)", alg, ours, value))
    for alg, value in paper.EXP9_ROBUST.items():
        ours = total["robust"].get(alg, np.nan)
        rows.append(_comparison("headline", f"robust {robust.label} units (of 48)", alg, ours,
                                value))
    for alg, value in paper.EXP9_MEAN_PAR2.items():
        rows.append(_comparison("headline", "mean PAR-2 (s)", alg, par2.get(alg, np.nan), value))
    return rows


def effect_rows(effects: pd.DataFrame, eps: list[Endpoint]) -> list[dict]:
    """Each Table 4 effect and Holm p beside the paper's."""
    keyed = {(ep.paper_key, b): ep.name for ep in eps for b in ep.pairs}
    rows = []
    for (key, base), ref in paper.EXP9_TABLE4.items():
        name = keyed.get((key, base))
        hit = effects[(effects["endpoint"] == name) & (effects["baseline"] == paper.label(base))]
        got = hit.iloc[0] if len(hit) else pd.Series({"effect": np.nan, "p_holm": np.nan})
        item = name or key
        rows.append(_comparison("Table 4", f"{item}: effect", base, got["effect"], ref.effect))
        rows.append(_comparison("Table 4", f"{item}: Holm p", base, got["p_holm"], ref.p_holm))
    return rows


def paper_table(core: pd.DataFrame, robust: S.RobustSuccess, effects: pd.DataFrame,
                eps: list[Endpoint], coverage: Coverage) -> Table:
    """The paper's Exp.9 headline numbers beside ours (difference = ours - paper)."""
    frame = pd.DataFrame(headline_rows(core, robust) + effect_rows(effects, eps))
    notes = (coverage.note(), "paper: spec experiments.md section 4 (the paper's Tables 3-4); "
                              "difference = ours - paper")
    return Table("paper_vs_ours", "Exp.9 headline numbers: paper vs this rerun", frame, notes,
                 {"paper": ".4g", "ours": ".4g", "difference": ".4g"})


# ------------------------------------------------------------------------------- figures


def dumbbell_figure(eps: list[Endpoint], out: Path) -> Path:
    """Paired means per comparator: success rate, PAR-2 and common-success time."""
    by_name = {ep.paper_key: ep for ep in eps}
    specs = ((paper.ENDPOINT_SUCCESS, "Seed-averaged success", "success rate (%)", 100.0, False),
             (paper.ENDPOINT_PAR2, "PAR-2 (all units)", "mean PAR-2 (s)", 1.0, False),
             (paper.ENDPOINT_TIME, "Common-success wall time", "mean time (ms)", 1000.0,
              False))
    panels = []
    for key, title, xlabel, scale, log in specs:
        rows = [figures.PairedMean(paper.label(b), scale * float(p["baseline"].mean()),
                                   scale * float(p["mira"].mean()), len(p))
                for b, p in by_name[key].pairs.items() if len(p)]
        panels.append(figures.DumbbellPanel(title, xlabel, rows, log))
    path = out / "dumbbell.png"
    figures.dumbbell(panels, path, "Exp.9 paired outcomes: comparator vs MIRA-PRM means over "
                                   "the same units")
    return path


def unit_log_ratios(pairs: pd.DataFrame) -> np.ndarray:
    """Per unit ``log2(b / MIRA)`` (> 0: MIRA lower; +1: half the baseline's value)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.log2(pairs["baseline"].to_numpy(float) / pairs["mira"].to_numpy(float))


def raincloud_figure(eps: list[Endpoint], out: Path, seed: int) -> Path:
    """Distributions of unit-level paired effects per comparator (time, PAR-2, length)."""
    by_name = {ep.paper_key: ep for ep in eps}
    log_label = "log2(baseline / MIRA)  (> 0 favours MIRA)"
    specs = ((paper.ENDPOINT_TIME, "Common-success time", log_label, unit_log_ratios),
             (paper.ENDPOINT_PAR2, "PAR-2 (failures included)", log_label, unit_log_ratios),
             (paper.ENDPOINT_LENGTH, "Path length (common success)",
              "100 (b - MIRA) / b  (%; > 0 favours MIRA)", unit_relative_effects))
    panels = [figures.RaincloudPanel(title, ylabel, [(paper.label(b), effect(p))
                                                     for b, p in by_name[key].pairs.items()])
              for key, title, ylabel, effect in specs]
    path = out / "raincloud.png"
    figures.raincloud(panels, path, "Exp.9 paired mission-level effects (descriptive; each "
                                    "point one map-mission unit)", seed)
    return path


# ------------------------------------------------------------------------------- entry


def analyze_exp9(records: pd.DataFrame, settings: Settings,
                 figures_dir: Path) -> tuple[list[Table], list[Path]]:
    """All Exp.9 tables, and the figures written into ``figures_dir``."""
    check_columns(records, REQUIRED)
    core = core_records(records, settings)
    cover = settings.counter.coverage(core, select_core)
    robust = S.robust_success(core, protocol_k=settings.protocol_k)
    roster = roster_of(core)
    eps = endpoints(core, robust)
    effects = effects_frame(eps, settings, roster)
    tables = [table3(core, robust, cover), table4(effects, settings, cover, robust)]
    if "node_ceiling" in records.columns and "nodes_resident_max" in records.columns:
        bound = select_ceiling(records)
        tables.append(resource_table(records, settings.counter.coverage(bound, select_ceiling)))
    if "min_clearance" in records.columns:
        tables.append(clearance_table(core, settings, roster, cover))
    tables.append(paper_table(core, robust, effects, eps, cover))
    figs = [dumbbell_figure(eps, figures_dir), raincloud_figure(eps, figures_dir, settings.seed)]
    return tables, figs
