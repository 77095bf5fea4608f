"""Plug-in planners: a `module:Class` named in a definition or on the command line, an
installed package's entry point, their identity (version) in the run key and the record, and
the errors a user gets for a plug-in that breaks the contract or changed since freezing.
"""

from __future__ import annotations

import json
import sys
import textwrap
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from _cli import run

from mira.campaign.manifest import load_manifest
from mira.campaign.spec import RunSpec
from mira.errors import InputError
from mira.pipeline import (
    analyze_experiment,
    ensure_manifest,
    freeze_experiment,
    repair_results,
    validate_experiment,
)
from mira.planners import plugins, registry
from mira.planners.plugins import KIND_ENTRY, PluginRef
from mira.run.campaign import run_campaign
from mira.util.seeding import stable_key

PLANNER = textwrap.dedent('''
    from dataclasses import dataclass
    from typing import ClassVar

    import numpy as np

    from mira.planners.base import REASON_NO_PATH, LegResult, failed_leg
    from mira.planners.geometry.astar_grid import astar
    from mira.planners.geometry.collision import polyline_length
    from mira.planners.legwise import LegwisePlanner


    @dataclass
    class GridPlanner(LegwisePlanner):
        """Grid A* legs, unshortened (a plug-in for the tests)."""

        detour: int = 0
        name = "grid"
        profile = "default"
        honours_ceiling: ClassVar[bool] = False
        accepts_updates: ClassVar[bool] = False
        profiles: ClassVar[dict] = {"detour": {"detour": 1}}

        def _leg(self, m, state, j):
            s, t = m.ends(j)
            res = astar(m.grid.free, tuple(s), tuple(t))
            if not res.found:
                return failed_leg(REASON_NO_PATH), False
            cells = np.asarray(res.cells, dtype=np.int64)
            return LegResult(True, cells, polyline_length(cells)), False


    class Undeclared:
        def plan_mission(self, *args):
            return None
''')

DEFINITION = textwrap.dedent('''
    title: "Plug-in test"
    factor: algorithm
    analysis: compare
    protocol: {deadline_s: 60, par_factor: 2, seeds_per_unit: 1, resamples: 50}
    maps:
      families:
        rooms: [101]
    missions: {patterns: [random], n_targets: 3, per_map: 2, seed_base: 0}
    seeds: 1
    conditions:
      - label: core
        node_ceiling: 120
        algorithms:
          - prm
          - {name: grid, entry: "grid_plugin:GridPlanner"}
          - {name: grid, entry: "grid_plugin:GridPlanner", profile: detour}
''')


@pytest.fixture
def study(tmp_path, monkeypatch):
    """A study folder with the plug-in module beside its definition; cwd is the folder."""
    (tmp_path / "experiments").mkdir()
    (tmp_path / "experiments" / "grid_plugin.py").write_text(PLANNER)
    (tmp_path / "experiments" / "plug.yaml").write_text(DEFINITION)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(registry, "_PLUGINS", {})
    monkeypatch.syspath_prepend(str(tmp_path / "experiments"))
    for module in ("grid_plugin", "gridplug_mod"):  # each test imports its own copy
        monkeypatch.delitem(sys.modules, module, raising=False)
    return tmp_path


def test_builtin_run_keys_do_not_depend_on_the_plugin_field():
    run = RunSpec("e", "c", "m", "x", "prm", "default", 3)
    assert run.run_key == stable_key("e", "c", "m", "x", "prm", "default", "{}", 3)
    tagged = RunSpec("e", "c", "m", "x", "prm", "default", 3, plugin='{"v":1}')
    other = RunSpec("e", "c", "m", "x", "prm", "default", 3, plugin='{"v":2}')
    assert len({run.run_key, tagged.run_key, other.run_key}) == 3


def test_register_class_plugin_profiles_overrides_and_version(study):
    spec = registry.register_plugin("grid", entry="grid_plugin:GridPlanner",
                                    base_dir=study / "experiments")
    assert registry.get_spec("grid") is spec
    assert list(spec.profiles) == ["default", "detour"]
    planner = spec.factory("detour")
    assert (planner.name, planner.profile, planner.detour) == ("grid", "detour", 1)
    assert spec.factory(overrides={"detour": 5}).detour == 5
    with pytest.raises(InputError, match="unknown parameter 'k'"):
        spec.factory(overrides={"k": 5})
    ref = spec.plugin
    assert ref.kind == KIND_ENTRY and ref.target == "grid_plugin:GridPlanner"
    assert ref.version.startswith("sha256:") and len(ref.version) == len("sha256:") + 64
    assert PluginRef.from_token(ref.token) == ref
    assert not spec.honours_ceiling and spec.bound_ceiling(120) is None
    assert "grid" in registry.algorithm_names()


@pytest.mark.parametrize("target, message", [
    ("grid_plugin:Undeclared", "must declare `honours_ceiling`"),
    ("grid_plugin:Missing", "has no attribute 'Missing'"),
    ("no_such_module:X", "cannot import module 'no_such_module'"),
    ("not a target", "expected module:Class"),
])
def test_broken_plugins_are_input_errors(study, target, message):
    with pytest.raises(InputError, match=message):
        registry.register_plugin("bad", entry=target, base_dir=study / "experiments")


def test_a_plugin_cannot_take_a_builtin_name(study):
    with pytest.raises(InputError, match="built-in algorithm"):
        registry.register_plugin("prm", entry="grid_plugin:GridPlanner")


def test_campaign_with_a_plugin_records_its_identity_and_refuses_a_changed_one(study):
    manifest = ensure_manifest("plug")
    runs = pq.read_table(study / "manifests" / "plug" / "runs.parquet")
    assert "plugin" in runs.column_names
    by_alg = {r.algorithm: r.plugin for r in manifest.runs}
    assert by_alg["prm"] == "" and json.loads(by_alg["grid"])["kind"] == "entry"
    summary = run_campaign(manifest, "results", jobs=1, progress=False,
                           plugin_dir=study / "experiments")
    assert summary.ran == 6 and summary.errors == 0
    table = pq.read_table(study / "results" / "plug" / "records")
    rows = table.select(["algorithm", "plugin", "status", "validated"]).to_pylist()
    grid = [r for r in rows if r["algorithm"] == "grid"]
    assert len(grid) == 4 and all(r["validated"] for r in grid)
    assert all(r["plugin"] == by_alg["grid"] for r in grid)
    assert all(r["plugin"] is None for r in rows if r["algorithm"] == "prm")

    (study / "experiments" / "grid_plugin.py").write_text(PLANNER + "\n# edited\n")
    registry._PLUGINS.clear()
    with pytest.raises(InputError, match="freeze the experiment again"):
        run_campaign(manifest, "results", jobs=1, progress=False,
                     plugin_dir=study / "experiments")
    problems = validate_experiment("plug").errors
    assert any("plug-in grid changed since freezing" in p for p in problems)

    new = load_manifest(freeze_experiment("plug"))      # the new version: new keys
    assert {r.plugin for r in new.runs if r.plugin} != {by_alg["grid"]}
    summary = run_campaign(new, "results", jobs=1, progress=False,
                           plugin_dir=study / "experiments")
    assert summary.ran == 4 and summary.skipped_done == 2      # prm's keys did not change
    assert any("not in the manifest" in p for p in validate_experiment("plug").errors)
    rep = repair_results("plug", Path("results"))
    assert rep.superseded == 4 and rep.superseded_file.is_file()
    assert pq.read_table(rep.superseded_file).num_rows == 4    # kept, not deleted
    assert not validate_experiment("plug").errors

    result = analyze_experiment("plug", resamples=200)
    cis = {t.name: t for t in result.tables}["compare_cis"].frame.set_index("algorithm")
    assert set(cis.index) == {"PRM", "grid", "grid:detour"}
    assert cis.loc["grid", "success_pct"] == 100.0 and cis.loc["grid", "maps"] == 1
    assert cis.loc["PRM", "success_pct_low"] <= cis.loc["PRM", "success_pct"] \
        <= cis.loc["PRM", "success_pct_high"]


def test_definition_errors_name_the_field(study):
    path = study / "experiments" / "bad.yaml"
    path.write_text(DEFINITION.replace('entry: "grid_plugin:GridPlanner"}',
                                       'entry: "grid_plugin:Nope"}', 1))
    with pytest.raises(InputError, match=r"bad.yaml: conditions\[0\].algorithms\[1\].entry: "):
        ensure_manifest("bad")
    path.write_text(DEFINITION.replace('entry: "grid_plugin:GridPlanner"}',
                                       'entry: "grid_plugin:GridPlanner", honours_ceiling: true}',
                                       1))
    with pytest.raises(InputError, match="honours_ceiling: only for a command"):
        ensure_manifest("bad")


def test_mira_plan_runs_a_module_class(study, capsys):
    (study / "grid_plugin.py").write_text(PLANNER)
    from mira.grid.families import generate_map
    from mira.grid.map_files import save_grid

    grid = generate_map("rooms", 101).grid
    save_grid(grid, study / "rooms.map")
    free = [tuple(map(int, c)) for c in zip(*grid.free.nonzero(), strict=True)]
    poses = f"{free[0][0]},{free[0][1]};{free[-1][0]},{free[-1][1]}"
    code, out, err = run(["plan", study / "rooms.map", "--poses", poses,
                          "--algorithm", "grid_plugin:GridPlanner", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["algorithm"] == "grid_plugin:GridPlanner" and doc["validated"] is True


def test_installed_entry_points_are_found_listed_and_versioned(study, capsys, monkeypatch):
    site = study / "site"
    dist = site / "gridplug-1.2.0.dist-info"
    dist.mkdir(parents=True)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: gridplug\nVersion: 1.2.0\n")
    (dist / "top_level.txt").write_text("gridplug_mod\n")
    (dist / "RECORD").write_text("gridplug_mod.py,,\n")
    (dist / "entry_points.txt").write_text(
        "[mira.planners]\ngrid-ep = gridplug_mod:GridPlanner\nbroken-ep = gridplug_mod:Nope\n")
    (site / "gridplug_mod.py").write_text(PLANNER)
    monkeypatch.syspath_prepend(str(site))
    plugins._distributions.cache_clear()
    try:
        spec = registry.get_spec("grid-ep")
        assert spec.plugin.kind == plugins.KIND_ENTRY_POINT
        assert spec.plugin.version == "gridplug 1.2.0"
        assert "entry point of gridplug 1.2.0" in spec.source
        code, out, err = run(["algorithms"], capsys)
        assert code == 0, err
        assert "grid-ep" in out and "from: entry point of gridplug 1.2.0" in out
        assert "broken-ep" in out and "not loadable" in out
        with pytest.raises(InputError, match="has no attribute 'Nope'"):
            registry.get_spec("broken-ep")
    finally:
        plugins._distributions.cache_clear()


MISBEHAVING = textwrap.dedent('''
    import json, sys, time
    mode = sys.argv[1]
    for line in sys.stdin:
        poses = json.loads(line)["poses"]
        legs = [[a, b] for a, b in zip(poses[:-1], poses[1:])]  # straight, walls or not
        if len(poses) > 1:  # a mission, not the warm-up request
            if mode == "crash":
                sys.exit(3)
            if mode == "garbage":
                print("{not json", flush=True)
                continue
            if mode == "slow":
                time.sleep(2.5)
        print(json.dumps({"legs": legs, "status": "ok"}), flush=True)
''')


def test_a_campaign_of_programs_records_cheats_timeouts_crashes_and_garbage(study):
    folder = study / "experiments"
    (folder / "fake.py").write_text(MISBEHAVING)
    example = Path(__file__).resolve().parents[2] / "examples" / "straight_line_planner.py"
    py = json.dumps(sys.executable)
    entries = "\n".join(
        f"      - {{name: {name}, command: [{py}, {json.dumps(arg)}{extra}]}}"
        for name, arg, extra in [("straight", str(example), ""), ("cheat", "fake.py", ', "ok"'),
                                 ("slow", "fake.py", ', "slow"'),
                                 ("crash", "fake.py", ', "crash"'),
                                 ("garbage", "fake.py", ', "garbage"')])
    (folder / "programs.yaml").write_text(
        DEFINITION.replace("deadline_s: 60", "deadline_s: 2")
        .split("    algorithms:")[0] + "    algorithms:\n" + entries + "\n")
    manifest = ensure_manifest("programs")
    summary = run_campaign(manifest, "results", jobs=1, progress=False, plugin_dir=folder)
    assert summary.ran == 10                                    # the campaign went on
    table = pq.read_table(study / "results" / "programs" / "records")
    rows = {}
    for r in table.select(["algorithm", "status", "failure_reason", "validated",
                           "collision_cells"]).to_pylist():
        rows.setdefault(r["algorithm"], []).append(r)
    assert all(r["status"] in ("ok", "failed") for r in rows["straight"])
    assert all(r["validated"] == (r["status"] == "ok") for r in rows["straight"])
    cheats = [r for r in rows["cheat"] if r["status"] == "ok"]
    assert len(cheats) == 2 and not any(r["validated"] for r in cheats)
    assert all(r["collision_cells"] > 0 for r in cheats)       # claimed ok through walls
    assert [r["status"] for r in rows["slow"]] == ["timeout", "timeout"]
    assert all(r["failure_reason"] == "deadline" for r in rows["slow"])
    for name, what in (("crash", "exit"), ("garbage", "JSON")):
        assert [r["status"] for r in rows[name]] == ["error", "error"]
        assert all(what in r["failure_reason"] and "fake.py" in r["failure_reason"]
                   for r in rows[name]), rows[name]


def test_mira_plan_runs_a_program(study, capsys):
    from mira.grid.families import generate_map
    from mira.grid.map_files import save_grid

    grid = generate_map("rooms", 101).grid
    save_grid(grid, study / "rooms.map")
    example = Path(__file__).resolve().parents[2] / "examples" / "straight_line_planner.py"
    code, out, err = run(["plan", study / "rooms.map", "--poses", "10,10;10,12", "--command",
                          f"{sys.executable} {example}", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["status"] == "ok" and doc["validated"] is True
    code, _, err = run(["plan", study / "rooms.map", "--poses", "10,10;10,12", "--command",
                        "./no-such-program"], capsys)
    assert code == 2 and "not found" in err


def test_ompl_planners_run_in_a_campaign_as_entry_point_plugins(study):
    pytest.importorskip("ompl")
    folder = study / "experiments"
    (folder / "omplmini.yaml").write_text(
        DEFINITION.split("    algorithms:")[0]
        + "    algorithms:\n      - prm\n      - ompl-prm\n      - ompl-rrt-connect\n")
    manifest = ensure_manifest("omplmini")
    tokens = {r.algorithm: r.plugin for r in manifest.runs}
    assert tokens["prm"] == ""
    for name in ("ompl-prm", "ompl-rrt-connect"):
        ref = PluginRef.from_token(tokens[name])
        assert ref.kind == plugins.KIND_ENTRY_POINT and "ompl 2.0.1" in ref.version
    summary = run_campaign(manifest, "results", jobs=1, progress=False, plugin_dir=folder)
    assert summary.ran == 6 and summary.errors == 0
    rows = pq.read_table(study / "results" / "omplmini" / "records").select(
        ["algorithm", "status", "validated", "node_ceiling", "nodes_resident_max"]).to_pylist()
    ompl = [r for r in rows if r["algorithm"].startswith("ompl-")]
    assert len(ompl) == 4 and all(r["validated"] == (r["status"] == "ok") for r in ompl)
    assert any(r["validated"] for r in ompl)
    prm_ompl = [r for r in ompl if r["algorithm"] == "ompl-prm"]
    assert all(r["node_ceiling"] == 120 and r["nodes_resident_max"] <= 120 for r in prm_ompl)
    assert all(r["node_ceiling"] is None for r in ompl if r["algorithm"] == "ompl-rrt-connect")


# --- one status per outcome: an overrun is a timeout for every kind of planner ---------------

SLEEPY = textwrap.dedent('''
    import time

    import numpy as np

    from mira.planners.base import Counters, LegResult, MissionResult, TimeBreakdown
    from mira.planners.geometry.collision import polyline_length


    class Sleepy:
        """Straight legs claimed ok, delivered 0.3 s after the deadline."""

        honours_ceiling = False
        accepts_updates = False
        profile = "default"

        def plan_mission(self, grid, poses, rng, budget, deadline, updates=()):
            time.sleep(max(0.0, deadline - time.perf_counter()) + 0.3)
            cells = [np.array([a, b], dtype=np.int64) for a, b in zip(poses[:-1], poses[1:])]
            legs = [LegResult(True, c, polyline_length(c)) for c in cells]
            return MissionResult("ok", None, legs, Counters(), TimeBreakdown())
''')


def _campaign_rows(study: Path, name: str, entries: list[str], deadline_s: float) -> dict:
    """Freeze and run a one-condition campaign of `entries`; its records by algorithm."""
    folder = study / "experiments"
    (folder / f"{name}.yaml").write_text(
        DEFINITION.replace("deadline_s: 60", f"deadline_s: {deadline_s}")
        .split("    algorithms:")[0] + "    algorithms:\n" + "\n".join(entries) + "\n")
    summary = run_campaign(ensure_manifest(name), "results", jobs=1, progress=False,
                           plugin_dir=folder)
    assert summary.ran == 2 * len(entries)
    rows: dict[str, list[dict]] = {}
    for r in pq.read_table(study / "results" / name / "records").to_pylist():
        rows.setdefault(r["algorithm"], []).append(r)
    assert not validate_experiment(name).errors                 # `mira validate` is clean
    return rows


def test_a_program_that_hangs_past_the_deadline_is_a_timeout_and_a_crash_an_error(study):
    folder = study / "experiments"
    (folder / "fake.py").write_text(MISBEHAVING.replace('"slow":\n', '"hang":\n')
                                    .replace("time.sleep(2.5)", "time.sleep(600)"))
    (folder / "sleepy_plugin.py").write_text(SLEEPY)
    py = json.dumps(sys.executable)
    rows = _campaign_rows(study, "overrun", [
        f"      - {{name: hang, command: [{py}, fake.py, hang]}}",
        f"      - {{name: crash, command: [{py}, fake.py, crash]}}",
        '      - {name: sleepy, entry: "sleepy_plugin:Sleepy"}'], deadline_s=1)
    for name in ("hang", "sleepy"):                              # both overran the deadline
        assert [r["status"] for r in rows[name]] == ["timeout", "timeout"], rows[name]
        assert all(r["failure_reason"] == "deadline" and not r["validated"]
                   and r["par2_s"] == 2 * 1.0 for r in rows[name])
    assert all(json.loads(r["diagnostics"])["answered"] is False for r in rows["hang"])
    assert all(json.loads(r["diagnostics"])["claimed_status"] == "ok" for r in rows["sleepy"])
    assert [r["status"] for r in rows["crash"]] == ["error", "error"]
    assert all("exited with code 3" in r["failure_reason"] and r["par2_s"] == 2.0
               for r in rows["crash"])


def test_an_overrun_is_a_timeout_for_every_kind_of_planner(study, monkeypatch):
    from mira.evaluate.mission import PlanningCall

    plain = PlanningCall.__call__

    def late(self, poses, rng, deadline):
        """The planner's own result, handed back just after the deadline."""
        result = plain(self, poses, rng, deadline)
        while time.perf_counter() <= deadline + 0.01:
            time.sleep(0.01)
        return result

    monkeypatch.setattr(PlanningCall, "__call__", late)
    example = Path(__file__).resolve().parents[2] / "examples" / "straight_line_planner.py"
    entries = ["      - prm",                                    # built-in
               '      - {name: grid, entry: "grid_plugin:GridPlanner"}',   # Python plug-in
               f"      - {{name: straight, command: [{json.dumps(sys.executable)}, "
               f"{json.dumps(str(example))}]}}"]                 # JSON Lines program
    try:
        import ompl  # noqa: F401
        entries.append("      - ompl-prm")                       # the OMPL adapter
    except ImportError:
        pass
    rows = _campaign_rows(study, "late", entries, deadline_s=0.5)
    assert len(rows) == len(entries)
    for name, recs in rows.items():
        assert [r["status"] for r in recs] == ["timeout", "timeout"], (name, recs)
        assert all(r["failure_reason"] == "deadline" and not r["validated"]
                   and r["wall_time_s"] > 0.5 and r["par2_s"] == 2 * 0.5 for r in recs)


def test_settle_turns_only_an_overrun_into_a_timeout():
    from mira.evaluate.outcome import settle
    from mira.planners.base import Counters, MissionResult, TimeBreakdown

    def result(status: str, reason: str | None = None) -> MissionResult:
        return MissionResult(status, reason, [], Counters(), TimeBreakdown())

    for status in ("ok", "failed"):
        late = settle(result(status, None if status == "ok" else "no_path"), 1.01, 1.0)
        assert (late.status, late.failure_reason) == ("timeout", "deadline")
        assert late.diagnostics == {"claimed_status": status}
        on_time = result(status)
        assert settle(on_time, 1.0, 1.0) is on_time
    for status in ("timeout", "error"):
        kept = result(status, "x")
        assert settle(kept, 5.0, 1.0) is kept
