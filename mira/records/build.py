"""Building records: one row from an evaluated run, or an error row for a run that raised."""

from __future__ import annotations

import json
from datetime import datetime
from typing import TYPE_CHECKING, Any

import numpy as np

from mira.campaign.spec import RUN_IDENTITY
from mira.records.schema import (
    CPU_COUNT,
    CPU_WAIT,
    FIELDS,
    HELD_BYTES,
    LEG_NOT_PLANNED,
    LOAD_AVG,
    MEM_GROWTH,
    PROVENANCE_FIELDS,
    TIME_PHASES,
    VALIDATION_FIELDS,
    RunInfo,
    finite_or_none,
)
from mira.util.protocol import STATUS_ERROR, par2

if TYPE_CHECKING:
    from collections.abc import Mapping

    from mira.campaign.spec import RunSpec
    from mira.evaluate.mission import Evaluation


def to_jsonable(obj: Any) -> Any:
    """Plain-JSON view of planner output: NumPy scalars and arrays unwrapped, NaN/inf -> None."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float):
        return finite_or_none(obj)
    return obj


def dumps(obj: Any) -> str:
    """Canonical JSON text (sorted keys, no NaN) for the `events` / `diagnostics` columns."""
    return json.dumps(to_jsonable(obj), sort_keys=True, separators=(",", ":"), allow_nan=False)


def _identity(run: RunSpec, info: RunInfo, node_ceiling: int | None) -> dict:
    return {
        "run_key": run.run_key, **{f: getattr(run, f) for f in RUN_IDENTITY},
        "seed": int(run.seed), "family": info.family, "pattern": info.pattern,
        "n_targets": info.n_targets, "node_ceiling": node_ceiling,
        "overrides": run.overrides, "sequence": run.sequence, "epochs": int(run.epochs),
        "closure": run.closure, "closure_before_leg": run.closure_before_leg,
        "n_legs": info.n_legs, "plugin": run.plugin or None,
        "scenario_bucket": info.bucket, "scenario_optimum": finite_or_none(info.optimum),
    }


def _pad(values: list, n: int, fill: object) -> list:
    return values + [fill] * max(0, n - len(values))


def _legs(evaluation: Evaluation) -> dict:
    """Per-leg lists, padded to the mission's leg count."""
    legs = evaluation.result.legs
    n = max(len(evaluation.poses) - 1, len(legs))
    ref = [finite_or_none(r.length) for r in evaluation.reference]
    return {
        "waypoints": _pad(evaluation.legs_waypoints(), n, []),
        "leg_success": _pad([bool(leg.success) for leg in legs], n, False),
        "leg_failure_reason": _pad([leg.failure_reason for leg in legs], n, LEG_NOT_PLANNED),
        "leg_length": _pad([finite_or_none(leg.length) if leg.success else None for leg in legs], n,
                           None),
        "leg_reference_length": _pad(ref, n, None),
        "leg_nodes_added": _pad([int(leg.nodes_added) for leg in legs], n, None),
        "leg_time_s": _pad([finite_or_none(leg.time_s) for leg in legs], n, None),
    }


def raw_path_length(evaluation: Evaluation) -> float | None:
    """Sum of the successful legs' lengths before post-processing; None when one is unknown."""
    raws = [float(leg.raw_length) for leg in evaluation.result.legs if leg.success]
    if not raws or not all(np.isfinite(raws)):
        return None
    return float(sum(raws))


def _validation(evaluation: Evaluation) -> dict:
    v = evaluation.validation
    out: dict[str, Any] = {name: int(getattr(v, name)) for name in VALIDATION_FIELDS}
    out["min_clearance"] = finite_or_none(v.min_clearance)
    return out


def _load(load: Mapping[str, float | int | None] | None) -> dict:
    """The machine-load columns (schema.LOAD_FIELDS) from a mapping; None where unknown."""
    load = load or {}
    cpus = load.get(CPU_COUNT)
    return {LOAD_AVG: finite_or_none(load.get(LOAD_AVG)),
            CPU_COUNT: None if cpus is None else int(cpus),
            CPU_WAIT: finite_or_none(load.get(CPU_WAIT))}


def record_from_evaluation(run: RunSpec, info: RunInfo, evaluation: Evaluation, *,
                           mem_growth_mb: float | None = None,
                           held_bytes: int | None = None,
                           load: Mapping[str, float | int | None] | None = None,
                           provenance: dict) -> dict:
    """One record from an evaluated run (its PAR-2 with the factor the run was evaluated with).

    `mem_growth_mb`, `held_bytes` and `load` (keyed by schema.LOAD_FIELDS) are what the
    runner measured (schema comments); None where not measured."""
    res = evaluation.result
    validated = bool(evaluation.validated)
    wall = float(evaluation.wall_time_s)
    rec = _identity(run, info, evaluation.node_ceiling)
    rec.update(
        status=res.status, failure_reason=res.failure_reason, validated=validated,
        wall_time_s=wall,
        prep_cold_s=finite_or_none(evaluation.prep_cold_s),
        prep_warm_s=finite_or_none(evaluation.prep_warm_s),
        par2_s=float(evaluation.par2_s),
        path_length=finite_or_none(evaluation.path_length),
        reference_length=finite_or_none(evaluation.reference_length),
        ref_ratio=finite_or_none(evaluation.ref_ratio), legs_completed=int(res.legs_completed),
        raw_path_length=raw_path_length(evaluation),
        **{k: int(v) for k, v in res.counters_dict().items()},
        **{f"t_{p}": finite_or_none(getattr(res.times, p)) for p in TIME_PHASES},
        **_validation(evaluation), **{MEM_GROWTH: finite_or_none(mem_growth_mb)},
        **{HELD_BYTES: None if held_bytes is None else int(held_bytes)}, **_load(load),
        **_legs(evaluation),
        events=dumps(res.events), diagnostics=dumps(res.diagnostics),
    )
    rec.update({k: provenance.get(k) for k in PROVENANCE_FIELDS})
    return rec


def error_record(run: RunSpec, info: RunInfo, message: str, *, node_ceiling: int | None,
                 deadline_s: float, par_factor: float, provenance: dict,
                 wall_time_s: float | None = None) -> dict:
    """The record of a run that raised: status `error`, the message as failure reason."""
    n = info.n_legs or 0
    rec = {name: None for name in FIELDS}
    rec.update(_identity(run, info, node_ceiling))
    rec.update(
        status=STATUS_ERROR, failure_reason=message, validated=False,
        wall_time_s=finite_or_none(wall_time_s),
        par2_s=par2(wall_time_s, False, deadline_s, par_factor),
        legs_completed=0,
        waypoints=[[] for _ in range(n)], leg_success=[False] * n,
        leg_failure_reason=[LEG_NOT_PLANNED] * n, leg_length=[None] * n,
        leg_reference_length=[None] * n, leg_nodes_added=[None] * n, leg_time_s=[None] * n,
        events="[]", diagnostics="{}",
    )
    rec.update({k: provenance.get(k) for k in PROVENANCE_FIELDS})
    return rec


def strip_event_times(events_json: str) -> str:
    """`events` without its timing entries (keys ending in `_time_s`)."""
    events = json.loads(events_json)
    return dumps([{k: v for k, v in e.items() if not k.endswith("_time_s")} for e in events])


def utc_now() -> datetime:
    """The current time, timezone-aware UTC (the `started_at` of a record)."""
    from datetime import UTC

    return datetime.now(UTC)
