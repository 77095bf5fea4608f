"""The record schema, its builders, the atomic part writer and the reader."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from mira.campaign.spec import RunSpec
from mira.evaluate.mission import evaluate_mission
from mira.grid.families import generate_map
from mira.grid.missions import generate_mission
from mira.records.build import (
    dumps,
    error_record,
    record_from_evaluation,
    strip_event_times,
    utc_now,
)
from mira.records.parts import part_files, read_frame, read_records, write_part
from mira.records.schema import (
    CPU_COUNT,
    CPU_WAIT,
    FIELDS,
    HELD_BYTES,
    LEG_NOT_PLANNED,
    LOAD_AVG,
    LOAD_FIELDS,
    MEM_GROWTH,
    PROVENANCE_FIELDS,
    SCHEMA,
    TIMING_FIELDS,
    RunInfo,
    content_fields,
    records_dir,
)
from mira.util.provenance import git_state, provenance

RUN = RunSpec("exp-t", "cond", "rooms-0", "m0", "prm", "default", 3, 60)
VOCABULARY = """run_key experiment condition map_id family mission_id pattern n_targets
algorithm profile seed node_ceiling overrides status failure_reason validated wall_time_s
par2_s path_length reference_length ref_ratio legs_completed nodes_initial nodes_added
nodes_resident_max edges collision_checks search_expansions refine_rounds t_priors
t_sampling t_connection t_queries t_refinement t_post collision_cells out_of_bounds_cells
invalid_segments goal_mismatches min_clearance mem_growth_mb held_bytes load_1m
cpu_count cpu_wait_share waypoints leg_success
leg_length leg_reference_length leg_nodes_added leg_time_s events"""
INFO = RunInfo(family="rooms", pattern="random", n_targets=3, n_legs=3)


def _prov() -> dict:
    return {**provenance(), "started_at": utc_now()}


@pytest.fixture(scope="module")
def evaluation():
    grid = generate_map("rooms", 0).grid
    poses = generate_mission(grid, "random", 3, 0).poses
    return evaluate_mission(grid, poses, "prm", RUN.rng(), seed=RUN.seed, node_ceiling=60)


def test_schema_has_the_record_vocabulary() -> None:
    wanted = set(VOCABULARY.split())
    assert wanted | set(PROVENANCE_FIELDS) <= set(FIELDS)
    assert SCHEMA.field("waypoints").type == pa.list_(pa.list_(pa.list_(pa.int32())))
    assert SCHEMA.field("node_ceiling").nullable
    assert not SCHEMA.field("run_key").nullable


def test_record_roundtrip(tmp_path: Path, evaluation) -> None:
    load = {LOAD_AVG: 1.25, CPU_COUNT: 2, CPU_WAIT: 0.125}
    rec = record_from_evaluation(RUN, INFO, evaluation, mem_growth_mb=1.5,
                                 held_bytes=4096, load=load, provenance=_prov())
    assert set(rec) == set(FIELDS)
    assert rec["run_key"] == RUN.run_key and rec["validated"]
    assert rec["par2_s"] == rec["wall_time_s"]
    assert len(rec["waypoints"]) == len(rec["leg_success"]) == 3
    write_part([rec], tmp_path / "part-000001.parquet")
    back = read_records(tmp_path).to_pylist()[0]
    for k in content_fields():
        assert back[k] == rec[k], k
    assert back["started_at"] == rec["started_at"]
    assert back["waypoints"][0][0] == list(evaluation.poses[0])
    assert (back[MEM_GROWTH], back[HELD_BYTES]) == (1.5, 4096)
    assert {k: back[k] for k in LOAD_FIELDS} == load
    assert set(LOAD_FIELDS) | {MEM_GROWTH} <= set(TIMING_FIELDS)  # vary by execution
    assert HELD_BYTES in content_fields()  # a function of the key


def test_par2_uses_the_factor_the_run_was_evaluated_with(evaluation) -> None:
    failed = dict(vars(evaluation))
    failed["deadline_s"] = 1e-9  # the run now misses the deadline
    failed["par_factor"] = 3.0
    ev = type(evaluation)(**failed)
    rec = record_from_evaluation(RUN, INFO, ev, provenance=_prov())
    assert not rec["validated"] and rec["par2_s"] == pytest.approx(3e-9)
    assert all(rec[k] is None for k in (MEM_GROWTH, HELD_BYTES, *LOAD_FIELDS))


def test_error_record(tmp_path: Path) -> None:
    rec = error_record(RUN, INFO, "ValueError: boom", node_ceiling=60, deadline_s=60.0,
                       par_factor=2.0, provenance=_prov())
    assert rec["status"] == "error" and rec["failure_reason"] == "ValueError: boom"
    assert rec["validated"] is False and rec["par2_s"] == 120.0
    assert rec["leg_failure_reason"] == [LEG_NOT_PLANNED] * 3
    path = tmp_path / "part-000001.parquet"
    write_part([rec], path)
    back = pq.read_table(path).to_pylist()[0]
    assert back["wall_time_s"] is None and back["events"] == "[]"


def test_nan_and_inf_become_null(tmp_path: Path) -> None:
    rec = error_record(RUN, INFO, "x", node_ceiling=None, deadline_s=60.0, par_factor=2.0,
                       provenance=_prov())
    rec.update(ref_ratio=math.nan, reference_length=math.inf, leg_length=[1.0, math.nan, None],
               min_clearance=float("-inf"))
    write_part([rec], tmp_path / "part-000001.parquet")
    back = read_records(tmp_path).to_pylist()[0]
    assert back["ref_ratio"] is None and back["reference_length"] is None
    assert back["min_clearance"] is None and back["leg_length"] == [1.0, None, None]
    assert back["node_ceiling"] is None


def test_writer_refuses_bad_records_and_leaves_nothing(tmp_path: Path) -> None:
    good = error_record(RUN, INFO, "x", node_ceiling=None, deadline_s=60.0, par_factor=2.0,
                        provenance=_prov())
    for bad in ({**good, "par2_s": math.nan}, {**good, "run_key": None},
                {**good, "status": "weird"}, {**good, "extra": 1}):
        with pytest.raises(ValueError):
            write_part([bad], tmp_path / "part-000001.parquet")
    assert list(tmp_path.iterdir()) == []


def test_write_is_atomic_on_failure(tmp_path: Path) -> None:
    rec = error_record(RUN, INFO, "x", node_ceiling=None, deadline_s=60.0, par_factor=2.0,
                       provenance=_prov())
    target = tmp_path / "part-000001.parquet"
    write_part([rec], target)
    before = target.read_bytes()
    with pytest.raises(ValueError):
        write_part([rec, {**rec, "status": None}], target)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]


def test_read_many_parts_and_old_files(tmp_path: Path) -> None:
    assert read_records(tmp_path / "nothing").num_rows == 0
    assert read_records(tmp_path / "nothing").schema.names == list(FIELDS)
    recs = [error_record(RunSpec("e", "c", "m", "q", "prm", "default", s), INFO, "x",
                         node_ceiling=None, deadline_s=60.0, par_factor=2.0,
                         provenance=_prov()) for s in range(5)]
    write_part(recs[:2], tmp_path / "part-000001.parquet")
    write_part(recs[2:], tmp_path / "part-000002.parquet")
    # an older part without a column (e.g. written before `diagnostics` existed)
    old = pq.read_table(tmp_path / "part-000002.parquet").drop_columns(["diagnostics"])
    pq.write_table(old, tmp_path / "part-000003.parquet")
    (tmp_path / ".part-000004.parquet.abc.tmp").write_bytes(b"torn")
    assert [p.name for p in part_files(tmp_path)] == [f"part-00000{i}.parquet" for i in (1, 2, 3)]
    table = read_records(tmp_path)
    assert table.num_rows == 8 and table.schema.equals(SCHEMA)
    assert table.column("diagnostics").null_count == 3
    frame = read_frame(tmp_path, ["run_key", "seed"])
    assert list(frame.columns) == ["run_key", "seed"] and len(frame) == 8
    with pytest.raises(ValueError):
        read_records(tmp_path, ["nope"])


def test_parts_written_before_the_memory_rename_and_the_load_columns(tmp_path: Path) -> None:
    """A part from before: `peak_mem_mb` (now mem_growth_mb), no held_bytes, no load columns.
    It reads under the new names, the new columns null (load unknown); rewriting its rows
    raw (old names) writes them under the new names."""
    recs = [error_record(RunSpec("e", "c", "m", "q", "prm", "default", s), INFO, "x",
                         node_ceiling=None, deadline_s=60.0, par_factor=2.0,
                         provenance=_prov()) for s in range(3)]
    for i, r in enumerate(recs):
        r[MEM_GROWTH] = 0.5 * i
    write_part(recs, tmp_path / "part-000001.parquet")
    table = pq.read_table(tmp_path / "part-000001.parquet")
    old = table.drop_columns([HELD_BYTES, *LOAD_FIELDS]).rename_columns(
        ["peak_mem_mb" if n == MEM_GROWTH else n for n in table.column_names
         if n not in (HELD_BYTES, *LOAD_FIELDS)])
    pq.write_table(old, tmp_path / "part-000001.parquet")
    back = read_records(tmp_path)
    assert back.schema.equals(SCHEMA)
    assert back.column(MEM_GROWTH).to_pylist() == [0.0, 0.5, 1.0]
    assert all(back.column(k).null_count == 3 for k in (HELD_BYTES, *LOAD_FIELDS))
    assert read_frame(tmp_path, [MEM_GROWTH])[MEM_GROWTH].tolist() == [0.0, 0.5, 1.0]
    raw = pq.read_table(tmp_path / "part-000001.parquet").to_pylist()
    assert "peak_mem_mb" in raw[0]
    write_part(raw, tmp_path / "part-000002.parquet")
    assert pq.read_schema(tmp_path / "part-000002.parquet").names == list(FIELDS)
    assert read_records(tmp_path).column(MEM_GROWTH).to_pylist() == [0.0, 0.5, 1.0] * 2


def test_json_columns_and_helpers() -> None:
    text = dumps([{"b": np.float64(np.nan), "a": np.int64(2), "event_time_s": 0.5,
                   "arr": np.array([1, 2])}])
    assert text == '[{"a":2,"arr":[1,2],"b":null,"event_time_s":0.5}]'
    assert strip_event_times(text) == '[{"a":2,"arr":[1,2],"b":null}]'
    assert records_dir("res", "exp1") == Path("res/exp1/records")


def test_provenance_cached_and_git_guarded(tmp_path: Path) -> None:
    p = provenance()
    assert p == provenance() and p["worker_pid"] > 0 and p["python_version"]
    assert "started_at" not in p
    assert git_state(tmp_path) == (None, None)  # not a checkout
