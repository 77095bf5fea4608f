"""Exp.5 (local repair vs full rebuild after a gate closure) analysis.

The method is the record's ``profile`` (``paper`` = local repair, ``full-rebuild``); the unit
is a mission x closure event (the condition). Per run, from the closure event in ``events``:
event time (``event_time_s``: from the map change to the end of the event leg) and nodes added
(repair + refinement during the event leg); from the per-leg lists: the event-level ratio (the
event leg's length / its reference) and the post-change ratio (the mean leg ratio from the
event leg on). Event time and nodes: means over the seeds with the event recorded; ratios:
validated seeds, missions whose seeds all validated. Local repair is tested against the
rebuild per closure (Wilcoxon, paired t, bootstrap CI; Holm per endpoint over the closures).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from mira.analysis.settings import Settings
from mira.analysis.tables import Table
from mira.errors import InputError
from mira.studies.paper import development as D
from mira.studies.paper import published_dev as P
from mira.studies.paper.exp2 import leg_array

LOCAL, REBUILD = P.EXP5_METHODS
EVENT_TIME = D.Measure("event_time_s", "event_time_s")
EVENT_NODES = D.Measure("event_nodes_added", "event_nodes_added")
EVENT_RATIO = D.Measure("event_ratio", "event_ratio", validated_only=True, complete_seeds=True)
POST_RATIO = D.Measure("post_ratio", "post_ratio", validated_only=True, complete_seeds=True)
MEASURES = (EVENT_TIME, EVENT_NODES, EVENT_RATIO, POST_RATIO, D.TIME)
ENDPOINTS = (D.Endpoint("event_time", "event time (s)", "event_time_s"),
             D.Endpoint("event_nodes", "event nodes added", "event_nodes_added"),
             D.Endpoint("event_ratio", "event-level ratio", "event_ratio"),
             D.Endpoint("post_ratio", "post-change ratio", "post_ratio"))
COLUMNS = ["condition", "algorithm", "units", "runs", "success_pct", "robust_pct",
           "event_time_s", "event_nodes_added", "event_ratio", "event_ratio_units",
           "post_ratio", "time_s"]
FORMATS = {"event_time_s": ".5f", "event_nodes_added": ".2f", "event_ratio": ".5f",
           "post_ratio": ".5f"}


def closure_event(events_json: object, closure: object) -> dict:
    """The run's closure event (the one named like the closure, else the first; {} if none)."""
    if not isinstance(events_json, str) or not events_json:
        return {}
    events = [e for e in json.loads(events_json) if isinstance(e, dict)]
    named = [e for e in events if e.get("name") == closure]
    return (named or events or [{}])[0]


def event_leg(event: dict, record: pd.Series) -> int | None:
    """The 0-based event leg: from the event, else the closure's ``closure_before_leg``."""
    leg = event.get("leg", record.get("closure_before_leg"))
    return None if leg is None or pd.isna(leg) else int(leg)


def event_row(record: pd.Series) -> pd.Series:
    """Event time, event nodes added, event-level and post-change ratios of one run."""
    ev = closure_event(record.get("events"), record.get("closure"))
    j = event_leg(ev, record)
    length, ref = leg_array(record.get("leg_length")), leg_array(record.get("leg_reference_length"))
    n = min(len(length), len(ref))
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = length[:n] / ref[:n]
    event_ratio = ratio[j] if j is not None and j < n else np.nan
    post = ratio[j:] if j is not None else np.zeros(0)
    post = post[np.isfinite(post)]
    return pd.Series({"event_time_s": ev.get("event_time_s", np.nan),
                      "event_nodes_added": ev.get("nodes_added", np.nan),
                      "event_ratio": event_ratio,
                      "post_ratio": float(post.mean()) if len(post) else np.nan})


def with_events(records: pd.DataFrame) -> pd.DataFrame:
    """The records with the method as ``algorithm`` and the per-event measures."""
    unknown = sorted(set(records["profile"]) - set(P.EXP5_PROFILES))
    if unknown:
        raise InputError(f"exp5: unknown method profile(s): {', '.join(map(str, unknown))}")
    events = records.apply(event_row, axis=1)
    out = records.assign(algorithm=records["profile"].map(P.EXP5_PROFILES))
    return pd.concat([out.drop(columns=[c for c in events.columns if c in out.columns]),
                      events.astype(float)], axis=1)


def reductions(pairs: pd.DataFrame) -> pd.DataFrame:
    """Per closure: local and rebuild means, change % / penalty and Holm p of each endpoint."""
    rows = []
    for cond, g in pairs.groupby("condition", sort=False):
        by = g.set_index("endpoint")
        row = {"condition": cond}
        for key, short, col in (("event_time", "time", "relative_pct"),
                                ("event_nodes", "nodes", "relative_pct"),
                                ("event_ratio", "event_ratio", "diff"),
                                ("post_ratio", "post_ratio", "diff")):
            hit = by.loc[key] if key in by.index else pd.Series(dtype=float)
            row.update({f"{short}_local": hit.get("mira_mean", np.nan),
                        f"{short}_rebuild": hit.get("baseline_mean", np.nan),
                        f"{short}_{'change_pct' if col == 'relative_pct' else 'penalty'}":
                            hit.get(col, np.nan),
                        f"{short}_p_holm": hit.get("p_wilcoxon_holm", np.nan)})
        rows.append(row)
    return pd.DataFrame(rows)


def reductions_table(pairs: pd.DataFrame, notes: list[str]) -> Table:
    """Relative reductions of local repair vs the rebuild, and the ratio penalties."""
    frame = reductions(pairs)
    fmt = {c: (".3g" if c.endswith("p_holm") else ".2f" if c.endswith("pct") else ".5g")
           for c in frame.columns if c != "condition"}
    return Table("exp5_reductions", "Local repair vs full rebuild per closure event", frame,
                 tuple(notes), fmt)


def analyze_exp5(records: pd.DataFrame, settings: Settings,
                 figures_dir: Path) -> tuple[list[Table], list[Path]]:
    """Exp.5 summary per closure x method, paired tests, reductions and the paper comparison."""
    D.require(records, ("profile", "events", "leg_length", "leg_reference_length"))
    cover = settings.counter.coverage(records)
    prep = D.prepare(with_events(records), settings, P.EXP5_CONDITIONS, P.EXP5_METHODS,
                     MEASURES, cover)
    notes = D.design_notes(prep, settings, P.EXP5_CONDITIONS, P.EXP5_METHODS)
    pairs = D.pairwise(prep.units, ENDPOINTS, prep.conditions, [REBUILD], settings, mira=LOCAL)
    pair_notes = [cover.note(), "unit: mission x closure event", *D.pairwise_notes(
        settings, P.label(LOCAL))]
    tables = [
        D.summary_table("exp5_local_repair", "Local repair vs full rebuild: per closure x "
                        "method", prep.summary, COLUMNS,
                        [*notes, "method: profile paper = local repair; event_time_s and "
                         "event_nodes_added from the closure event (mean over the seeds "
                         "with it); event_ratio: event leg length / reference; post_ratio: "
                         "mean leg ratio from the event leg on (both over missions whose "
                         "seeds all validated); time_s: whole-mission wall time"], FORMATS),
        D.pairwise_table("exp5_pairwise", "Local repair vs full rebuild: paired tests per "
                         "closure", pairs, ENDPOINTS, pair_notes),
        reductions_table(pairs, [*pair_notes, "change_pct: 100 (local - rebuild) / rebuild "
                                              "(negative = local lower); penalty: local - "
                                              "rebuild ratio"]),
        D.paper_table("Exp.5", P.EXP5_HEADLINES, {"summary": prep.summary, "pairwise": pairs},
                      cover),
    ]
    return tables, []
