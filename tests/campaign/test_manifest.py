"""Frozen manifests: freeze/load round trip, determinism, tamper detection and checks."""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml

from mira.campaign import manifest as mf
from mira.campaign.spec import Design, MapSpec, MissionSpec, Protocol, RunSpec
from mira.errors import InputError, MissionError
from mira.grid.families import generate_map
from mira.grid.map_files import load_closures, load_grid, save_closures, save_grid
from mira.grid.missions import generate_mission
from mira.grid.occupancy import OccupancyGrid

EXP = "exp-test"


def _split_grid() -> OccupancyGrid:
    """A 30x40 map split by a wall into a big left part and a small right pocket."""
    free = np.ones((30, 40), dtype=bool)
    free[[0, -1], :] = False
    free[:, [0, -1]] = False
    free[:, 30] = False
    return OccupancyGrid(free)


def _write_file_map(source: Path) -> None:
    """The file map of the test design, with a closure sidecar."""
    (source / "maps").mkdir(parents=True, exist_ok=True)
    save_grid(_split_grid(), source / "maps" / "split.map")
    save_closures({"door": np.array([[10, 10], [11, 10]])}, source / "maps" / "split.map")


def _design(protocol: Protocol | None = None, seeds: int = 3, **mission_overrides) -> Design:
    """A small design: gate-closure, regular and a file map; four missions; a few runs."""
    maps = (MapSpec("gate", "gate-closure", seed=1),
            MapSpec("reg", "regular", seed=2, params={"aisle": 4}),
            MapSpec("split", "file", path="maps/split.map"))
    missions = (MissionSpec("gate-m1", "gate", "cross-zone", 4, seed=11, **mission_overrides),
                MissionSpec("gate-m2", "gate", "distributed", 3, seed=12),
                MissionSpec("reg-m1", "reg", "random", 2, seed=13),
                MissionSpec("split-m1", "split", "random", 2, seed=14, min_separation=3.0))
    runs = []
    for m in missions:
        for algorithm, ceiling in (("mira", 40), ("prm", None)):
            for seed in range(seeds):
                runs.append(RunSpec(EXP, "base", m.map_id, m.mission_id, algorithm, "default",
                                    seed, node_ceiling=ceiling))
    runs.append(RunSpec(EXP, "closure", "gate", "gate-m1", "mira", "repair", 0,
                        closure="gate-upper", closure_before_leg=1))
    return Design(EXP, protocol or Protocol(), maps, missions, tuple(runs),
                  expected_records=len(runs))


@pytest.fixture
def source(tmp_path: Path) -> Path:
    """A source directory holding the file map."""
    src = tmp_path / "src"
    _write_file_map(src)
    return src


@pytest.fixture
def frozen(tmp_path: Path, source: Path) -> Path:
    """A frozen manifest of the test design."""
    return mf.freeze(_design(), tmp_path / "manifest", source)


def _sha(path: Path) -> str:
    """Hex SHA-256 of a file."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _reseal(directory: Path, text_edit=None) -> None:
    """Update manifest.yaml's file hashes (and optionally edit it), then its self hash."""
    path = directory / mf.MANIFEST_FILE
    body = "".join(path.read_text().splitlines(keepends=True)[:-1])
    for name, old in yaml.safe_load(body)["files"].items():
        if (directory / name).exists():
            body = body.replace(old, _sha(directory / name))
    if text_edit is not None:
        body = text_edit(body)
    digest = hashlib.sha256(body.encode()).hexdigest()
    path.write_text(body + f"{mf.SELF_HASH_KEY}: {digest}\n")


def _rewrite(directory: Path, name: str, table: pa.Table) -> None:
    """Replace a table by a hand-edited one and reseal the manifest."""
    pq.write_table(table, directory / name)
    _reseal(directory)


def _kinds(problems: list[mf.Problem]) -> set[str]:
    """The kinds of some problems."""
    return {p.kind for p in problems}


# --------------------------------------------------------------------------- round trip


def test_round_trip(frozen: Path, source: Path) -> None:
    design = _design()
    m = mf.load_manifest(frozen)
    assert m.experiment == EXP and m.directory == frozen and m.protocol == design.protocol
    assert m.expected_records == design.expected_records
    assert list(m.maps) == ["gate", "reg", "split"]
    gate = generate_map("gate-closure", 1)
    assert np.array_equal(m.maps["gate"].grid.free, gate.grid.free)
    assert m.maps["gate"].grid.digest() == gate.grid.digest()
    assert set(m.maps["gate"].closures) == set(gate.closures)
    for event, cells in gate.closures.items():
        assert np.array_equal(m.maps["gate"].closures[event], cells)
    assert m.maps["reg"].spec == design.maps[1]
    assert np.array_equal(m.maps["split"].grid.free, load_grid(source / "maps/split.map").free)
    assert set(m.maps["split"].closures) == {"door"}
    expected = generate_mission(gate.grid, "cross-zone", 4, 11, keep_out=gate.keep_out)
    assert np.array_equal(m.missions["gate-m1"].poses, expected.poses)
    assert m.missions["gate-m1"].n_targets == 4
    assert m.runs == design.runs
    assert [r.run_key for r in m.runs] == [r.run_key for r in design.runs]
    assert mf.check_manifest(frozen, design) == []


def test_manifest_yaml_contents(frozen: Path) -> None:
    doc = yaml.safe_load((frozen / mf.MANIFEST_FILE).read_text())
    assert doc["experiment"] == EXP and doc["generator_version"] == mf.GENERATOR_VERSION
    assert doc["protocol"] == dataclasses.asdict(Protocol())
    assert doc["counts"] == {"maps": 3, "missions": 4, "run_keys": 25, "expected_records": 25}
    assert doc["summary"]["algorithms"] == ["mira", "prm"]
    assert doc["summary"]["node_ceilings"] == [40, None]
    assert set(doc["files"]) == set(mf.TABLE_FILES)
    for name, digest in doc["files"].items():
        assert _sha(frozen / name) == digest


def test_gate_missions_avoid_closure_cells(frozen: Path) -> None:
    m = mf.load_manifest(frozen)
    gate = generate_map("gate-closure", 1)
    for mid in ("gate-m1", "gate-m2"):
        poses = m.missions[mid].poses
        assert not gate.keep_out[poses[:, 0], poses[:, 1]].any()


def test_double_freeze_is_byte_identical(tmp_path: Path, source: Path) -> None:
    a = mf.freeze(_design(), tmp_path / "a", source)
    b = mf.freeze(_design(), tmp_path / "b", source)
    for name in (*mf.TABLE_FILES, mf.MANIFEST_FILE):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_runs_schema_covers_runspec() -> None:
    fields = {f.name for f in dataclasses.fields(RunSpec)} | {"run_key"}
    assert set(mf.RUNS_SCHEMA_WITH_PLUGIN.names) == fields
    assert fields - set(mf.RUNS_SCHEMA.names) == {"plugin"}  # written only when used


def test_large_run_table_round_trips(tmp_path: Path, source: Path) -> None:
    base = _design()
    runs = tuple(RunSpec(EXP, f"c{i % 7}", "reg", "reg-m1", "prm", "default", i)
                 for i in range(5000))
    design = dataclasses.replace(base, runs=runs, expected_records=len(runs))
    m = mf.load_manifest(mf.freeze(design, tmp_path / "big", source))
    assert m.runs == runs


# --------------------------------------------------------------------------- tampering


@pytest.mark.parametrize("name", mf.TABLE_FILES)
def test_tampered_table_detected(frozen: Path, name: str) -> None:
    path = frozen / name
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))
    with pytest.raises(InputError, match=name):
        mf.load_manifest(frozen)
    problems = mf.check_manifest(frozen)
    assert any(p.kind == mf.HASH_MISMATCH and name in p.message for p in problems)


def test_tampered_manifest_field_detected(frozen: Path) -> None:
    path = frozen / mf.MANIFEST_FILE
    path.write_text(path.read_text().replace("deadline_s: 60.0", "deadline_s: 30.0"))
    with pytest.raises(InputError, match=mf.MANIFEST_FILE):
        mf.load_manifest(frozen)
    problems = mf.check_manifest(frozen)
    assert [p.kind for p in problems] == [mf.HASH_MISMATCH]
    assert mf.MANIFEST_FILE in problems[0].message


def test_deleted_file_reported(frozen: Path) -> None:
    (frozen / mf.MISSIONS_FILE).unlink()
    with pytest.raises(InputError, match=mf.MISSIONS_FILE):
        mf.load_manifest(frozen)
    problems = mf.check_manifest(frozen)
    assert [p.kind for p in problems] == [mf.MISSING_FILE]
    assert mf.MISSIONS_FILE in problems[0].message


def test_not_frozen(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not frozen"):
        mf.load_manifest(tmp_path)
    assert [p.kind for p in mf.check_manifest(tmp_path)] == [mf.NOT_FROZEN]


def test_unparsable_manifest_reported(frozen: Path) -> None:
    (frozen / mf.MANIFEST_FILE).write_text("experiment: [unclosed\n")
    with pytest.raises(InputError, match=mf.MANIFEST_FILE):
        mf.load_manifest(frozen)
    assert [p.kind for p in mf.check_manifest(frozen)] == [mf.HASH_MISMATCH, mf.MALFORMED]


def test_tampered_malformed_field_reports_hash_first(frozen: Path) -> None:
    path = frozen / mf.MANIFEST_FILE
    path.write_text(path.read_text().replace("deadline_s: 60.0", "deadline_s: soon"))
    with pytest.raises(InputError, match="edited after freezing"):
        mf.load_manifest(frozen)
    assert [p.kind for p in mf.check_manifest(frozen)] == [mf.HASH_MISMATCH, mf.MALFORMED]


def test_count_mismatch_reported(frozen: Path) -> None:
    _reseal(frozen, lambda body: body.replace("maps: 3", "maps: 4"))
    problems = mf.check_manifest(frozen)
    assert _kinds(problems) == {mf.COUNT}
    assert "counts.maps is 4" in problems[0].message


# --------------------------------------------------------------------------- content checks


def test_duplicate_run_keys_reported(frozen: Path) -> None:
    runs = pq.read_table(frozen / mf.RUNS_FILE)
    rows = runs.to_pylist()
    rows[-2] = rows[0]   # same count; the summary is unchanged
    _rewrite(frozen, mf.RUNS_FILE, pa.Table.from_pylist(rows, schema=runs.schema))
    problems = mf.check_manifest(frozen)
    assert _kinds(problems) == {mf.DUPLICATE}
    assert mf.RUNS_FILE in problems[0].message and rows[0]["run_key"] in problems[0].message
    with pytest.raises(InputError, match="duplicate run keys"):
        mf.load_manifest(frozen)


def test_schema_mismatch_reported(frozen: Path) -> None:
    runs = pq.read_table(frozen / mf.RUNS_FILE).drop_columns(["epochs"])
    runs = runs.append_column("note", pa.array(["x"] * runs.num_rows))
    _rewrite(frozen, mf.RUNS_FILE, runs)
    problems = mf.check_manifest(frozen)
    assert _kinds(problems) == {mf.SCHEMA}
    text = " ".join(p.message for p in problems)
    assert "missing columns: epochs" in text and "unexpected columns: note" in text
    with pytest.raises(InputError, match=mf.RUNS_FILE):
        mf.load_manifest(frozen)


def test_unknown_map_reference_reported(frozen: Path) -> None:
    runs = pq.read_table(frozen / mf.RUNS_FILE)
    rows = runs.to_pylist()
    rows[0]["mission_id"] = "nowhere"
    _rewrite(frozen, mf.RUNS_FILE, pa.Table.from_pylist(rows, schema=runs.schema))
    problems = mf.check_manifest(frozen)
    assert mf.UNKNOWN_REF in _kinds(problems)
    assert any("nowhere" in p.message for p in problems if p.kind == mf.UNKNOWN_REF)
    assert mf.RUN_KEY in _kinds(problems)   # the key no longer matches its fields


def _move_pose(directory: Path, mission_id: str, index: int, cell: tuple[int, int]) -> None:
    """Rewrite one pose of one mission in the missions table, and reseal."""
    table = pq.read_table(directory / mf.MISSIONS_FILE)
    rows = table.to_pylist()
    row = next(r for r in rows if r["mission_id"] == mission_id)
    row["poses"][index] = list(cell)
    _rewrite(directory, mf.MISSIONS_FILE, pa.Table.from_pylist(rows, schema=table.schema))


def test_pose_in_obstacle_reported(frozen: Path) -> None:
    _move_pose(frozen, "gate-m1", 2, (0, 63))
    problems = mf.check_manifest(frozen)
    assert _kinds(problems) == {mf.POSE_OBSTACLE}
    assert "gate-m1" in problems[0].message and "(0,63)" in problems[0].message
    assert mf.MISSIONS_FILE in problems[0].message
    with pytest.raises(InputError, match="in an obstacle"):
        mf.load_manifest(frozen)


def test_pose_out_of_bounds_reported(frozen: Path) -> None:
    _move_pose(frozen, "reg-m1", 1, (96, 5))
    assert _kinds(mf.check_manifest(frozen)) == {mf.POSE_BOUNDS}


def test_unreachable_pose_reported(frozen: Path) -> None:
    _move_pose(frozen, "split-m1", 1, (15, 35))   # the pocket right of the wall
    problems = mf.check_manifest(frozen)
    assert _kinds(problems) == {mf.POSE_UNREACHABLE}
    assert "not reachable" in problems[0].message


def test_pose_on_closure_reported(frozen: Path) -> None:
    _move_pose(frozen, "split-m1", 0, (10, 10))
    assert mf.POSE_CLOSURE in _kinds(mf.check_manifest(frozen))


def test_seeds_per_unit_warning(tmp_path: Path, source: Path) -> None:
    design = _design(Protocol(seeds_per_unit=5))
    out = mf.freeze(design, tmp_path / "m", source)
    problems = mf.check_manifest(out, design)
    # the closure run is a unit of one seed, so the count ranges over 1-3
    assert [(p.kind, p.severity) for p in problems] == [(mf.SEEDS, mf.WARNING)]
    assert "seeds per unit, the protocol prescribed 5" in problems[0].message
    assert "5/5 robust-success endpoint is not testable" in problems[0].message
    assert mf.load_manifest(out).protocol.seeds_per_unit == 5


def test_seeds_per_unit_plain_message(tmp_path: Path, source: Path) -> None:
    base = _design(Protocol(seeds_per_unit=5))
    runs = tuple(r for r in base.runs if r.closure is None)
    design = dataclasses.replace(base, runs=runs, expected_records=len(runs))
    problems = mf.check_manifest(mf.freeze(design, tmp_path / "m", source), design)
    assert problems[0].message.endswith(
        "3 seeds per unit, the protocol prescribed 5: the 5/5 robust-success endpoint is not "
        "testable")


def test_seeds_match_protocol_no_warning(tmp_path: Path, source: Path) -> None:
    base = _design(Protocol(seeds_per_unit=3))
    runs = tuple(r for r in base.runs if r.closure is None)
    design = dataclasses.replace(base, runs=runs, expected_records=len(runs))
    assert mf.check_manifest(mf.freeze(design, tmp_path / "m", source), design) == []


def test_design_mismatch_reported(frozen: Path) -> None:
    design = _design()
    extra = RunSpec(EXP, "base", "reg", "reg-m1", "prm", "default", 99)
    changed = dataclasses.replace(design, runs=(*design.runs, extra), expected_records=99)
    problems = mf.check_manifest(frozen, changed)
    assert _kinds(problems) == {mf.DESIGN}
    text = " ".join(p.message for p in problems)
    assert "26 run keys" in text and "99 expected records" in text and extra.run_key in text


# --------------------------------------------------------------------------- export


def test_export_maps(frozen: Path, tmp_path: Path) -> None:
    m = mf.load_manifest(frozen)
    out = tmp_path / "export"
    written = mf.export_maps(m, out)
    assert sorted(p.name for p in written) == sorted(
        ["gate.map", "gate.closures.json", "reg.map", "split.map", "split.closures.json"])
    for map_id, fmap in m.maps.items():
        assert np.array_equal(load_grid(out / f"{map_id}.map").free, fmap.grid.free)
    closures = load_closures(out / "gate.map", m.maps["gate"].grid.shape)
    assert set(closures) == set(m.maps["gate"].closures)
    for event, cells in closures.items():
        assert np.array_equal(cells, m.maps["gate"].closures[event])


# --------------------------------------------------------------------------- failed freeze


def test_failed_freeze_leaves_no_manifest(tmp_path: Path, source: Path) -> None:
    design = _design(min_separation=60.0)   # gate-m1 cannot place 4 targets 60 cells apart
    out = tmp_path / "m"
    with pytest.raises(MissionError, match="gate-m1"):
        mf.freeze(design, out, source)
    assert not (out / mf.MANIFEST_FILE).exists()
    with pytest.raises(InputError, match="not frozen"):
        mf.load_manifest(out)


def test_failed_write_removes_old_manifest(frozen: Path, source: Path,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    from mira.campaign.manifest import freezing

    real = freezing.write_atomic

    def failing(target, writer):
        """write_atomic that fails on the runs table."""
        if Path(target).name == mf.RUNS_FILE:
            raise OSError("disk full")
        real(target, writer)

    monkeypatch.setattr(freezing, "write_atomic", failing)
    with pytest.raises(OSError):
        mf.freeze(_design(), frozen, source)
    assert not (frozen / mf.MANIFEST_FILE).exists()
    assert [p.kind for p in mf.check_manifest(frozen)] == [mf.NOT_FROZEN]


def test_freeze_rejects_bad_designs(tmp_path: Path, source: Path) -> None:
    design = _design()
    dup = dataclasses.replace(design, runs=(*design.runs, design.runs[0]))
    with pytest.raises(InputError, match="duplicate run keys"):
        mf.freeze(dup, tmp_path / "a", source)
    orphan = RunSpec(EXP, "base", "reg", "gate-m1", "prm", "default", 0)
    with pytest.raises(InputError, match="gate-m1"):
        mf.freeze(dataclasses.replace(design, runs=(orphan,)), tmp_path / "b", source)
    bad_closure = RunSpec(EXP, "c", "reg", "reg-m1", "prm", "default", 0, closure="gate-upper")
    with pytest.raises(InputError, match="unknown closure"):
        mf.freeze(dataclasses.replace(design, runs=(bad_closure,)), tmp_path / "c", source)
    with pytest.raises(InputError, match="source directory"):
        mf.freeze(design, tmp_path / "d")
    assert not any((tmp_path / d / mf.MANIFEST_FILE).exists() for d in "abcd")


@pytest.mark.parametrize(("old", "new"), [("deadline_s: 60.0", "deadline_s: soon"),
                                          ("resamples: 20000", "resamples: 2.5"),
                                          ("resamples: 20000", "bootstraps: 20000"),
                                          ("  run_keys: 25\n", "")])
def test_malformed_manifest_field_reported(frozen: Path, old: str, new: str) -> None:
    _reseal(frozen, lambda body: body.replace(old, new))
    problems = mf.check_manifest(frozen)
    assert [p.kind for p in problems] == [mf.MALFORMED]
    assert mf.MANIFEST_FILE in problems[0].message
    with pytest.raises(InputError, match=mf.MANIFEST_FILE):
        mf.load_manifest(frozen)
