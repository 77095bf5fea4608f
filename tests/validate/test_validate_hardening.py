"""Failures an attack campaign found in `mira validate / run / analyze`, each from its
reproduction: unusable part files, results paths that are files, forged derived fields,
consistent manifest forgeries (`--deep`) and the modes of atomically written files."""

import os
import shutil
import stat
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml
from _cli import run

from mira.campaign.manifest.encode import _manifest_text, _parquet_bytes, _sha256
from mira.campaign.manifest.layout import MANIFEST_FILE, MAPS_FILE, MISSIONS_FILE, SELF_HASH_KEY
from mira.grid.occupancy import OccupancyGrid
from mira.records.parts import part_files, read_records, write_part
from mira.records.schema import records_dir

REPO = Path(__file__).resolve().parents[2]
EXP = "smoke"
KINDS = ("truncated", "zero-byte", "flipped-byte", "foreign")


def _opts(results: Path, manifests: Path = REPO / "manifests") -> list:
    return ["--experiments-dir", REPO / "experiments", "--manifests-dir", manifests,
            "--results-dir", results]


@pytest.fixture(scope="module")
def complete(tmp_path_factory) -> Path:
    """A finished smoke campaign in three part files (20 + 20 + 24 records)."""
    results = tmp_path_factory.mktemp("complete") / "results"
    capsys = _NoCapture()
    for limit in ("20", "20", None):
        extra = ["--limit", limit] if limit else []
        code, _, _ = run(["run", EXP, "--no-memory", "--jobs", "2", *extra, *_opts(results)],
                         capsys)
        assert code == 0
    assert len(part_files(records_dir(results, EXP))) == 3
    return results


class _NoCapture:
    """capsys stand-in for the module fixture (its output is not inspected)."""

    def readouterr(self):
        return "", ""


@pytest.fixture
def results(complete, tmp_path) -> Path:
    out = tmp_path / "results"
    shutil.copytree(complete, out)
    return out


def _keys(results: Path) -> list[str]:
    return read_records(records_dir(results, EXP), ["run_key"]).column("run_key").to_pylist()


def _expected_keys() -> list[str]:
    return pq.read_table(REPO / "manifests" / EXP / "runs.parquet",
                         columns=["run_key"]).column("run_key").to_pylist()


def _corrupt(path: Path, kind: str) -> None:
    """Break one part file the way the attack campaign did."""
    data = path.read_bytes()
    if kind == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif kind == "zero-byte":
        path.write_bytes(b"")
    elif kind == "flipped-byte":
        meta = pq.ParquetFile(path).metadata.row_group(0)
        chunk = max((meta.column(i) for i in range(meta.num_columns)),
                    key=lambda c: c.total_compressed_size)
        pos = chunk.data_page_offset + chunk.total_compressed_size // 2
        flipped = bytearray(data)
        flipped[pos] ^= 0xFF
        path.write_bytes(bytes(flipped))
    else:  # a foreign Parquet table named like a part: the manifest's run table
        shutil.copyfile(REPO / "manifests" / EXP / "runs.parquet", path)


def _bad_part(results: Path, kind: str) -> Path:
    path = part_files(records_dir(results, EXP))[1]
    _corrupt(path, kind)
    return path


@pytest.mark.parametrize("kind", KINDS)
def test_validate_reports_an_unusable_part_as_one_problem(capsys, results, kind):
    path = _bad_part(results, kind)
    code, out, err = run(["validate", EXP, *_opts(results)], capsys)
    assert code == 1, out + err
    naming = [line for line in out.splitlines() if str(path) in line]
    assert len(naming) == 1 and naming[0].startswith("problem: "), out
    assert "unreadable record part" in naming[0] and "mira repair" in naming[0]
    assert "Traceback" not in out + err


@pytest.mark.parametrize("kind", KINDS)
def test_analyze_refuses_an_unusable_part_naming_it(capsys, results, kind):
    path = _bad_part(results, kind)
    code, out, err = run(["analyze", EXP, "--resamples", "200", *_opts(results)], capsys)
    assert code == 2, out + err
    assert str(path) in err and "mira repair" in err and len(err.strip().splitlines()) == 1
    assert not (results / EXP / "tables").exists()


@pytest.mark.parametrize("kind", KINDS)
def test_run_refuses_then_repair_quarantines_and_the_run_completes(capsys, results, kind):
    records = records_dir(results, EXP)
    parts = part_files(records)
    path = _bad_part(results, kind)
    broken = path.read_bytes()
    kept = {p.name: p.read_bytes() for p in parts if p != path}

    code, _, err = run(["run", EXP, "--no-memory", "--jobs", "1", *_opts(results)], capsys)
    assert code == 2 and str(path) in err and f"mira repair {EXP}" in err, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert sorted(p.name for p in part_files(records)) == sorted(p.name for p in parts)

    code, out, _ = run(["repair", EXP, "--results-dir", results], capsys)
    assert code == 0 and str(path) in out, out
    quarantined = results / EXP / "quarantine" / path.name
    assert quarantined.read_bytes() == broken  # kept, byte for byte
    assert not path.exists()
    assert {n: (records / n).read_bytes() for n in kept} == kept  # readable parts untouched

    code, out, err = run(["run", EXP, "--no-memory", "--jobs", "1", *_opts(results)], capsys)
    assert code == 0, err
    keys = _keys(results)
    assert len(keys) == len(set(keys)) and sorted(keys) == sorted(_expected_keys())
    code, out, _ = run(["validate", EXP, *_opts(results)], capsys)
    assert code == 0 and "clean: manifest and results" in out, out
    assert quarantined.read_bytes() == broken


def test_repair_never_overwrites_a_quarantined_file(capsys, results):
    first = _bad_part(results, "zero-byte")
    (results / EXP / "quarantine").mkdir()
    (results / EXP / "quarantine" / first.name).write_bytes(b"earlier")
    code, out, _ = run(["repair", EXP, "--results-dir", results], capsys)
    assert code == 0
    names = {p.name for p in (results / EXP / "quarantine").glob("part-*")}
    assert names == {first.name, first.name.replace(".parquet", ".1.parquet")}
    assert (results / EXP / "quarantine" / first.name).read_bytes() == b"earlier"


def test_repair_waits_for_no_runner(capsys, results):
    from mira.run.store import exclusive, lock_path

    path = _bad_part(results, "truncated")
    with exclusive(lock_path(results, EXP)):  # a `mira run` holding the results
        code, _, err = run(["repair", EXP, "--results-dir", results], capsys)
    assert code == 2 and err.startswith("mira: error:")
    assert path.exists() and not (results / EXP / "quarantine").exists()


def test_results_dir_or_records_that_is_a_file(capsys, tmp_path, results):
    a_file = tmp_path / "a-file"
    a_file.write_text("not a folder")
    code, out, err = run(["validate", EXP, *_opts(a_file)], capsys)
    assert code == 2 and str(a_file) in err and "clean" not in out
    code, _, err = run(["run", EXP, "--no-memory", *_opts(a_file)], capsys)
    assert code == 2 and str(a_file) in err

    records = records_dir(results, EXP)
    shutil.rmtree(records)
    records.write_text("not a folder")
    code, out, _ = run(["validate", EXP, *_opts(results)], capsys)
    assert code == 1 and str(records) in out and "clean" not in out, out
    code, _, err = run(["run", EXP, "--no-memory", *_opts(results)], capsys)
    assert code == 2 and str(records) in err
    code, _, err = run(["analyze", EXP, *_opts(results)], capsys)
    assert code == 2 and str(records) in err


def _edit_rows(results: Path, edit) -> None:
    for path in part_files(records_dir(results, EXP)):
        rows = pq.read_table(path).to_pylist()
        for row in rows:
            edit(row)
        write_part(rows, path)


@pytest.mark.parametrize(("field", "edit"), [
    ("ref_ratio", lambda r: r.update(ref_ratio=1.0) if r["ref_ratio"] is not None else None),
    ("par2_s", lambda r: r.update(par2_s=0.0)),
    ("path_length", lambda r: r.update(path_length=r["path_length"] * 0.9)
     if r["path_length"] else None),
])
def test_plain_validate_recomputes_derived_fields(capsys, results, field, edit):
    _edit_rows(results, edit)
    code, out, _ = run(["validate", EXP, *_opts(results)], capsys)
    assert code == 1, out
    assert any(line.startswith(f"problem: {field}: ") for line in out.splitlines()), out


def test_validated_flag_forgery_plain_and_a_failed_record_forgery_deep(capsys, results):
    part = part_files(records_dir(results, EXP))[0]
    rows = pq.read_table(part).to_pylist()
    ok = next(r for r in rows if r["validated"])
    ok.update(validated=False, par2_s=120.0)  # consistent: par2 follows the flag
    write_part(rows, part)
    code, out, _ = run(["validate", EXP, *_opts(results)], capsys)
    assert code == 1 and f"record {ok['run_key']}: not validated" in out, out

    ok.update(validated=True, par2_s=ok["wall_time_s"])
    failed = next(r for r in rows if r["status"] == "failed" and r["legs_completed"])
    failed["collision_cells"] += 3
    write_part(rows, part)
    code, out, _ = run(["validate", EXP, *_opts(results)], capsys)
    assert code == 0, out  # plain validate re-validates the ok records only
    code, out, _ = run(["validate", EXP, "--deep", *_opts(results)], capsys)
    assert code == 1 and failed["run_key"] in out and "collision_cells" in out, out


def _rehash(directory: Path, name: str, table: pa.Table) -> None:
    """Write a forged table and update manifest.yaml's file hash and self hash."""
    blob = _parquet_bytes(table)
    (directory / name).write_bytes(blob)
    doc = yaml.safe_load((directory / MANIFEST_FILE).read_text())
    doc.pop(SELF_HASH_KEY)
    doc["files"][name] = _sha256(blob)
    (directory / MANIFEST_FILE).write_text(_manifest_text(doc))


@pytest.fixture
def manifests(tmp_path) -> Path:
    out = tmp_path / "manifests"
    shutil.copytree(REPO / "manifests" / EXP, out / EXP)
    return out


def _poses(directory: Path) -> set[tuple[int, int]]:
    missions = pq.read_table(directory / MISSIONS_FILE).to_pylist()
    return {tuple(p) for m in missions for p in m["poses"]}


def test_deep_catches_a_consistent_map_forgery(capsys, tmp_path, manifests):
    directory = manifests / EXP
    maps = pq.read_table(directory / MAPS_FILE)
    rows = maps.to_pylist()
    row = rows[0]
    h, w = row["height"], row["width"]
    free = np.unpackbits(np.frombuffer(row["free_bits"], np.uint8), count=h * w
                         ).reshape(h, w).astype(bool)
    blocked = np.argwhere(~free)
    cell = tuple(blocked[len(blocked) // 2])  # open one wall cell (no pose is on a wall)
    assert cell not in _poses(directory)
    free[cell] = True
    row["free_bits"] = np.packbits(free, axis=None).tobytes()
    row["digest"] = OccupancyGrid(free, row["resolution"]).digest()
    _rehash(directory, MAPS_FILE, pa.Table.from_pylist(rows, schema=maps.schema))

    opts = _opts(tmp_path / "no-results", manifests)
    code, out, _ = run(["validate", EXP, *opts], capsys)
    assert code == 0 and "clean" in out, out  # the forgery is consistent
    code, out, _ = run(["validate", EXP, "--deep", *opts], capsys)
    assert code == 1 and f"map '{row['map_id']}' differs" in out, out


def test_deep_catches_a_consistent_moved_pose(capsys, tmp_path, manifests):
    directory = manifests / EXP
    maps = {r["map_id"]: r for r in pq.read_table(directory / MAPS_FILE).to_pylist()}
    missions = pq.read_table(directory / MISSIONS_FILE)
    rows = missions.to_pylist()
    mission = rows[0]
    m = maps[mission["map_id"]]
    free = np.unpackbits(np.frombuffer(m["free_bits"], np.uint8), count=m["height"] * m["width"]
                         ).reshape(m["height"], m["width"]).astype(bool)
    r, c = mission["poses"][1]
    taken = _poses(directory)
    moved = next((r + dr, c + dc) for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0))
                 if free[r + dr, c + dc] and (r + dr, c + dc) not in taken)
    mission["poses"][1] = list(moved)  # a 4-neighbour: same component, still reachable
    _rehash(directory, MISSIONS_FILE, pa.Table.from_pylist(rows, schema=missions.schema))

    opts = _opts(tmp_path / "no-results", manifests)
    code, out, _ = run(["validate", EXP, *opts], capsys)
    assert code == 0 and "clean" in out, out
    code, out, _ = run(["validate", EXP, "--deep", *opts], capsys)
    assert code == 1 and f"mission '{mission['mission_id']}'" in out and "pose 1" in out, out


def test_deep_is_clean_on_an_honest_campaign(capsys, results):
    code, out, _ = run(["validate", EXP, "--deep", *_opts(results)], capsys)
    assert code == 0 and "clean: manifest and results (deep)" in out, out


@pytest.fixture
def umask():
    def set_mask(mask: int) -> None:
        os.umask(mask)

    old = os.umask(0o022)
    yield set_mask
    os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_atomic_writes_get_normal_file_modes(capsys, tmp_path, complete, umask):
    umask(0o022)
    rows = pq.read_table(part_files(records_dir(complete, EXP))[0]).to_pylist()
    write_part(rows, tmp_path / "records" / "part-000001.parquet")
    assert _mode(tmp_path / "records" / "part-000001.parquet") == 0o644
    code, _, _ = run(["freeze", EXP, "--experiments-dir", REPO / "experiments",
                      "--manifests-dir", tmp_path / "manifests"], capsys)
    assert code == 0
    for name in (MANIFEST_FILE, MAPS_FILE, MISSIONS_FILE, "runs.parquet"):
        assert _mode(tmp_path / "manifests" / EXP / name) == 0o644, name
    umask(0o077)  # the umask is respected, as by a plain open()
    write_part(rows, tmp_path / "private" / "part-000001.parquet")
    assert _mode(tmp_path / "private" / "part-000001.parquet") == 0o600
