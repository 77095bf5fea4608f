"""`mira export EXP --format ompl`: OMPL benchmark logs that OMPL's own parser loads, every run
exactly once with its values (the parser: tests/fixtures/ompl/, copied from OMPL)."""

import hashlib
import importlib.util
import re
import sqlite3
from pathlib import Path

import pytest
from _cli import run

from mira.records.ompl_export import (
    ABORT,
    CRASH,
    EXACT_SOLUTION,
    INFEASIBLE,
    TIMEOUT,
    ompl_status,
)
from mira.records.ompl_log import (
    INTEGER,
    REAL,
    TEXT,
    LogExperiment,
    PlannerBlock,
    Property,
    render_log,
)
from mira.records.parts import read_usable_records

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "ompl"
PARSER = FIXTURES / "_benchmark_statistics.py"
PARSER_SHA256 = "f1f4e65f6ed4042d62e8df2106bf437db855c0b813bbf04519bce2b405b532e1"
OMPL_LOG = FIXTURES / "ompl-2.0.1-rrtconnect-prm.log"

DEFINITION = """\
title: "OMPL export test"
factor: algorithm and ceiling
protocol: {deadline_s: 60, par_factor: 2, resamples: 200}
maps:
  families:
    rooms: [101]
    random: [101]
missions:
  patterns: [cross-zone]
  n_targets: 3
  per_map: 1
seeds: 2
conditions:
  - label: core
    node_ceiling: 120
    algorithms: [{name: mira-prm, profile: paper}, prm]
  - label: tight
    node_ceiling: 12
    seeds: [0]
    algorithms: [prm]
"""
RUNS = 10
"""2 missions x (2 algorithms x 2 seeds + 1 x 1)."""


def _parser():
    spec = importlib.util.spec_from_file_location("ompl_benchmark_statistics", PARSER)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _load(db: Path, logs: list[Path], capsys=None) -> sqlite3.Connection:
    """OMPL's readBenchmarkLog and computeViews, as `ompl_benchmark_statistics.py -d db`."""
    parser = _parser()
    parser.readBenchmarkLog(str(db), [str(p) for p in logs], False)
    parser.computeViews(str(db), False)
    if capsys is not None:
        capsys.readouterr()  # its "Processing ..." lines
    return sqlite3.connect(db)


class _Capture:
    """A stand-in for capsys in a module fixture (the CLI's output is not checked there)."""

    def readouterr(self):
        return "", ""


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    root = tmp_path_factory.mktemp("ompl-export")
    (root / "experiments").mkdir()
    (root / "experiments" / "tiny.yaml").write_text(DEFINITION)
    dirs = ["--experiments-dir", root / "experiments", "--manifests-dir", root / "manifests",
            "--results-dir", root / "results"]
    code, _, err = run(["run", "tiny", "--jobs", "1", "--no-memory", *dirs], _Capture())
    assert code == 0, err
    return root, dirs


@pytest.fixture(scope="module")
def exported(campaign):
    root, dirs = campaign
    code, _, err = run(["export", "tiny", "--format", "ompl", *dirs], _Capture())
    assert code == 0, err
    out_dir = root / "results" / "tiny" / "ompl"
    logs = sorted(out_dir.glob("*.log"))
    db = root / "tiny.db"
    conn = _load(db, logs)
    records = read_usable_records(root / "results", "tiny").to_pylist()
    return out_dir, logs, conn, {r["run_key"]: r for r in records}


def test_one_log_per_mission_written_to_the_results_folder(exported):
    out_dir, logs, conn, records = exported
    missions = {r["mission_id"] for r in records.values()}
    assert {p.stem for p in logs} == missions and len(missions) == 2
    assert not list(out_dir.glob(".*"))  # no temporary file left behind
    names = [n for (n,) in conn.execute("SELECT name FROM experiments ORDER BY name")]
    assert names == sorted(f"tiny/{m}" for m in missions)


def test_every_run_appears_exactly_once_with_its_values(exported):
    _, _, conn, records = exported
    cur = conn.cursor()
    cur.row_factory = sqlite3.Row
    rows = cur.execute(
        "SELECT runs.*, plannerConfigs.name AS planner, experiments.name AS exp "
        "FROM runs JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid "
        "JOIN experiments ON experiments.id = runs.experimentid").fetchall()
    assert len(rows) == len(records) == RUNS
    assert sorted(r["run_key"] for r in rows) == sorted(records)
    statuses = set()
    for row in rows:
        rec = records[row["run_key"]]
        ok = rec["status"] == "ok"
        statuses.add(rec["status"])
        assert row["exp"] == f"tiny/{rec['mission_id']}"
        assert row["time"] == rec["wall_time_s"]
        assert row["solved"] == int(ok) and row["validated"] == int(rec["validated"])
        assert row["solution_length"] == (rec["path_length"] if ok else None)
        assert row["graph_states"] == rec["nodes_resident_max"]
        assert row["graph_motions"] == rec["edges"]
        assert row["nodes_added"] == rec["nodes_added"]
        assert row["collision_checks"] == rec["collision_checks"]
        assert row["seed"] == rec["seed"] and row["par2"] == rec["par2_s"]
        assert row["reference_ratio"] == rec["ref_ratio"]
        assert row["failure_reason"] == rec["failure_reason"]
        assert row["peak_memory"] is None  # --no-memory
        assert row["status"] == ompl_status(rec["status"], rec["failure_reason"])
        profile = " (paper)" if rec["profile"] == "paper" else ""
        assert row["planner"] == f"{rec['algorithm']}{profile} [{rec['condition']}]"
    assert statuses == {"ok", "failed"}  # both kinds exported (prm fails at 12 nodes)


def test_experiment_fields_are_the_protocols(exported):
    _, logs, conn, records = exported
    rows = conn.execute("SELECT timelimit, memorylimit, runcount, version, seed, totaltime, "
                        "name, family, pattern, targets, map_height, map_width, setup "
                        "FROM experiments").fetchall()
    version = next(iter(records.values()))["mira_version"]
    for limit, memory, count, ver, seed, total, name, family, pattern, targets, h, w, setup in rows:
        mission = name.split("/", 1)[1]
        mine = [r for r in records.values() if r["mission_id"] == mission]
        assert (limit, memory, ver, seed) == (60.0, 0.0, f"MIRA {version}", "0")
        assert count == -1  # 2 seeds in core, 1 in tight: no common run count, line left out
        assert total == pytest.approx(sum(r["wall_time_s"] for r in mine))
        assert (family, pattern, targets, h, w) == (mine[0]["family"], "cross-zone", 3, 96, 128)
        assert f"mission {mission}" in setup and "deadline 60 s" in setup
    settings = dict(conn.execute("SELECT name, settings FROM plannerConfigs").fetchall())
    assert len(settings) == 3
    assert "node ceiling = 12" in settings["prm [tight]"]
    assert "profile = paper" in settings["mira-prm (paper) [core]"]
    enums = conn.execute("SELECT value, description FROM enums WHERE name = 'status'").fetchall()
    assert dict(enums)[EXACT_SOLUTION] == "Exact solution" and dict(enums)[ABORT] == "Abort"
    best = conn.execute("SELECT COUNT(*) FROM bestPlannerConfigs").fetchone()
    assert best == (3,)


def _skeleton(path: Path) -> list[str]:
    """The log's line kinds, as OMPL's grammar names them (counts and values dropped)."""
    kinds = [("version", r"\S+ version \S+"), ("experiment", r"Experiment .+"),
             ("exp_property_count", r"\d+ experiment properties"),
             ("hostname", r"Running on \S+"), ("date", r"Starting at .*"),
             ("random_seed", r"\d+ is the random seed"),
             ("time_limit", r"\S+ seconds per run"), ("memory_limit", r"\S+ MB per run"),
             ("num_runs", r"\d+ runs per planner"),
             ("total_time", r"\S+ seconds spent to collect the data"),
             ("num_enums", r"\d+ enum type"), ("enum", r"status(\|[^|]+)+"),
             ("num_planners", r"\d+ planners")]
    lines = path.read_text().splitlines()
    out, i = [], 0
    while i < len(lines):
        line = lines[i]
        if line == "<<<|":
            i = lines.index("|>>>", i) + 1
            out.append("multi_line_string")
            continue
        kind = next((k for k, pat in kinds if re.fullmatch(pat, line)), None)
        if kind == "num_planners":
            out.append(kind)
            break
        if kind is not None:
            out.append(kind)
        elif not out or out[-1] != "exp_property":
            out.append("exp_property")
        i += 1
    return out


def test_the_layout_is_the_one_ompl_writes(exported):
    _, logs, _, _ = exported
    ompl = _skeleton(OMPL_LOG)
    ours = _skeleton(logs[0])
    # OMPL writes a CPU-info block after the setup block and always the run count; ours has
    # no CPU information, and no common run count here (both are optional in the grammar).
    assert ompl == ["version", "experiment", "exp_property_count", "exp_property", "hostname",
                    "date", "multi_line_string", "multi_line_string", "random_seed",
                    "time_limit", "memory_limit", "num_runs", "total_time", "num_enums",
                    "enum", "num_planners"]
    expected = [k for k in ompl if k != "num_runs"]
    expected.remove("multi_line_string")
    assert ours == expected
    text = logs[0].read_text()
    for block in text.split("\n.\n")[:-1]:  # every planner block ends with a "." line
        run_rows = [ln for ln in block.splitlines() if ln.endswith("; ")]
        n_props = int(re.search(r"^(\d+) properties for each run$", block, re.M).group(1))
        n_runs = int(re.search(r"^(\d+) runs$", block, re.M).group(1))
        assert len(run_rows) == n_runs and all(ln.count("; ") == n_props for ln in run_rows)
    assert text.endswith("\n.\n")


def test_ompls_own_log_and_ours_load_into_one_database(exported, tmp_path):
    _, logs, _, records = exported
    conn = _load(tmp_path / "both.db", [*logs, OMPL_LOG])
    versions = dict(conn.execute("SELECT version, COUNT(*) FROM experiments GROUP BY version"))
    assert versions == {"MIRA " + next(iter(records.values()))["mira_version"]: 2,
                        "OMPL 2.0.1": 1}
    assert conn.execute("SELECT COUNT(*) FROM runs").fetchone() == (RUNS + 6,)
    ompl_rows = conn.execute("SELECT status, solved, run_key FROM runs JOIN plannerConfigs "
                             "ON plannerConfigs.id = runs.plannerid "
                             "WHERE plannerConfigs.name LIKE 'geometric_%'").fetchall()
    assert ompl_rows == [(EXACT_SOLUTION, 1, None)] * 6  # one status enum shared by both


def test_reexport_rewrites_the_same_files_and_leaves_others_alone(campaign, exported,
                                                                   capsys):
    root, dirs = campaign
    out_dir, logs, _, _ = exported
    before = {p.name: p.read_bytes() for p in logs}
    (out_dir / "notes.log").write_text("mine\n")
    code, out, _ = run(["export", "tiny", "--format", "ompl", *dirs], capsys)
    assert code == 0 and "2 OMPL benchmark log(s)" in out and "10 runs (of 10 run keys)" in out
    assert "1 other .log file(s)" in out and (out_dir / "notes.log").read_text() == "mine\n"
    assert {p.name: p.read_bytes() for p in logs} == before
    (out_dir / "notes.log").unlink()


def test_out_option_writes_elsewhere(campaign, tmp_path, capsys):
    _, dirs = campaign
    code, _, _ = run(["export", "tiny", "--format", "ompl", "--out", tmp_path / "arena",
                      *dirs], capsys)
    assert code == 0 and len(list((tmp_path / "arena").glob("*.log"))) == 2


@pytest.mark.parametrize(("argv", "needle"), [
    (["export", "nosuch", "--format", "ompl"], "not found"),
    (["export", "tiny", "--format", "csv"], "unknown format"),
])
def test_bad_input_exits_2_with_one_line(campaign, capsys, argv, needle):
    _, dirs = campaign
    code, _, err = run([*argv, *dirs], capsys)
    assert code == 2 and needle in err and len(err.strip().splitlines()) == 1


def test_no_records_exits_2(tmp_path, capsys):
    (tmp_path / "experiments").mkdir()
    (tmp_path / "experiments" / "tiny.yaml").write_text(DEFINITION)
    dirs = ["--experiments-dir", tmp_path / "experiments", "--manifests-dir",
            tmp_path / "manifests", "--results-dir", tmp_path / "results"]
    code, _, err = run(["export", "tiny", "--format", "ompl", *dirs], capsys)
    assert code == 2 and "no records" in err and "mira run tiny" in err
    assert run(["freeze", "tiny", *dirs[:4]], capsys)[0] == 0
    code, _, err = run(["export", "tiny", "--format", "ompl", *dirs], capsys)
    assert code == 2 and "no records" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "results" / "tiny" / "ompl").exists()


def test_status_as_ompls_planner_status():
    assert ompl_status("ok", None) == EXACT_SOLUTION == 6
    assert ompl_status("timeout", "deadline") == TIMEOUT == 4
    assert ompl_status("error", None) == CRASH == 7
    assert ompl_status("failed", "no_path") == ABORT == 8
    assert ompl_status("failed", "unreachable") == INFEASIBLE == 9


def _tiny_log(keys: list[str]) -> LogExperiment:
    props = (Property("run key", TEXT), Property("time", REAL), Property("nodes", INTEGER))
    runs = tuple((k, 0.5, None) for k in keys)
    return LogExperiment(name="x/m", library="MIRA", version="0", host="h", date="d",
                         setup="s", seed=0, time_limit_s=1.0, memory_limit_mb=0.0,
                         total_time_s=1.0, properties=props,
                         planners=(PlannerBlock("p q", (("k", "v"),), runs),))


def test_run_keys_that_read_as_numbers_stay_text(tmp_path, capsys):
    keys = ["0123456789012345", "1234e56789012345", "6e990ac2a38ef9e6"]
    log = tmp_path / "keys.log"
    log.write_text(render_log(_tiny_log(keys)))
    conn = _load(tmp_path / "keys.db", [log], capsys)
    assert conn.execute("SELECT run_key, typeof(run_key), nodes FROM runs").fetchall() == [
        (k, "text", None) for k in keys]


@pytest.mark.parametrize(("change", "needle"), [
    ({"name": "two words"}, "one word"),
    ({"host": ""}, "one word"),
    ({"setup": "a\n|>>> b"}, "|>>>"),
])
def test_render_refuses_what_the_parser_would_misread(change, needle):
    import dataclasses

    with pytest.raises(ValueError, match=re.escape(needle)):
        render_log(dataclasses.replace(_tiny_log(["a"]), **change))
    with pytest.raises(ValueError, match="lower-case"):
        Property("Run-Key", TEXT)


def test_the_parser_is_ompls_unchanged():
    assert hashlib.sha256(PARSER.read_bytes()).hexdigest() == PARSER_SHA256
    spec = importlib.util.find_spec("ompl")
    assert spec is not None, "the ompl package (a test extra: make test installs it) is missing"
    installed = Path(spec.origin).parent / "_benchmark_statistics.py"
    if installed.is_file():
        assert installed.read_bytes() == PARSER.read_bytes()


def test_an_unreadable_part_exits_2_naming_it(campaign, tmp_path, capsys):
    import shutil

    root, dirs = campaign
    results = tmp_path / "results"
    shutil.copytree(root / "results" / "tiny" / "records", results / "tiny" / "records")
    (results / "tiny" / "records" / "part-999999.parquet").write_bytes(b"not parquet")
    code, _, err = run(["export", "tiny", "--format", "ompl", *dirs[:4], "--results-dir",
                        results], capsys)
    assert code == 2 and "part-999999.parquet" in err and "mira repair" in err
    assert not (results / "tiny" / "ompl").exists()
