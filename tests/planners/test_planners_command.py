"""Planners in any language: CommandPlanner speaking JSON Lines to an external program
(docs/planner-protocol.md), with the example planner and misbehaving programs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mira.errors import InputError
from mira.grid.occupancy import OccupancyGrid
from mira.planners import command
from mira.planners.base import Budget, MapUpdate
from mira.planners.command import CommandPlanner, PlannerProgramError, grace_s
from mira.util.protocol import REASON_DEADLINE, STATUS_FAILED, STATUS_OK, STATUS_TIMEOUT
from mira.validate.validator import segment_cells, validate_mission

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "straight_line_planner.py"
THROUGH_GAP = np.array([[2, 2], [13, 17]], dtype=np.int64)
"""One leg whose straight segment passes the wall's gap (rows 6-9 at column 10)."""
THROUGH_WALL = np.array([[2, 2], [2, 17], [13, 17]], dtype=np.int64)
"""Leg 1's straight segment crosses the wall at row 2 (no gap there)."""

FAKE = r'''
import json, os, sys, time
mode = sys.argv[1]
log = sys.argv[2] if len(sys.argv) > 2 else None
for line in sys.stdin:
    req = json.loads(line)
    poses = req["poses"]
    if log:
        with open(log, "a") as fh:
            fh.write(line)
    legs = [[a, b] for a, b in zip(poses[:-1], poses[1:])]
    reply = {"legs": legs, "status": "ok",
             "counters": {"collision_checks": 4, "made_up_counter": 9},
             "diagnostics": {"pid": os.getpid(), "cwd": os.getcwd()}}
    if len(poses) > 1:  # a mission (the warm-up request has one pose and no legs)
        if mode == "crash":
            sys.stderr.write("boom: the planner fell over\n")
            sys.stderr.flush()
            sys.exit(3)
        if mode == "garbage":
            print("this is not json", flush=True)
            continue
        if mode == "hang":
            time.sleep(600)
        if mode.startswith("slow:") and len(poses) > 2:
            time.sleep(float(mode[5:]))
        if mode == "chatty":
            sys.stderr.write("x" * 100000 + "\n" * 50)
            sys.stderr.flush()
        if mode == "wrong-legs":
            reply["legs"] = legs[:-1]
        if mode == "ok-empty":
            reply["legs"][-1] = []
        if mode == "float-cells":
            reply["legs"][0] = [[2.5, 2], poses[1]]
        if mode == "bad-status":
            reply["status"] = "great"
        if mode == "failed-leg":
            reply["legs"][0] = []
            reply["status"] = "failed"
        if mode == "extra-line":
            print(json.dumps(reply), flush=True)
    print(json.dumps(reply), flush=True)
'''


def tiny_grid() -> OccupancyGrid:
    """16x20 free cells, a wall at column 10 with a gap in rows 6-9 (the conformance map)."""
    free = np.ones((16, 20), dtype=bool)
    free[:, 10] = False
    free[6:10, 10] = True
    return OccupancyGrid(free, name="tiny")


@pytest.fixture(autouse=True)
def _fresh_programs():
    """Every test starts and ends with no program running."""
    command.shutdown()
    yield
    command.shutdown()


@pytest.fixture
def fake(tmp_path):
    """argv of the fake program in one mode (optionally logging each request to a file)."""
    script = tmp_path / "fake_planner.py"
    script.write_text(FAKE)

    def argv(mode: str, log: Path | None = None) -> list[str]:
        return [sys.executable, str(script), mode, *([str(log)] if log else [])]

    return argv


def plan(planner: CommandPlanner, poses: np.ndarray, *, seed: int = 0, deadline_s: float = 5.0,
         ceiling: int | None = None, grid: OccupancyGrid | None = None):
    return planner.plan_mission(grid or tiny_grid(), poses, np.random.default_rng(seed),
                                Budget(ceiling), time.perf_counter() + deadline_s)


def legs_of(result) -> list[np.ndarray]:
    return [leg.waypoints for leg in result.legs]


def gone(pid: int, within_s: float = 3.0) -> bool:
    """True once `pid` no longer runs (absent, or a zombie waiting for its parent)."""
    stop = time.monotonic() + within_s
    while time.monotonic() < stop:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (FileNotFoundError, ProcessLookupError):
            return True
        if state in ("Z", "X"):
            return True
        time.sleep(0.02)
    return False


# --- the example planner ---------------------------------------------------------------------


def test_example_solves_a_free_mission_and_its_path_validates():
    planner = CommandPlanner("straight-line", [sys.executable, str(EXAMPLE)], ROOT)
    res = plan(planner, THROUGH_GAP)
    assert res.status == STATUS_OK and res.failure_reason is None and res.success
    assert legs_of(res)[0].tolist() == THROUGH_GAP.tolist()
    assert res.legs[0].length == pytest.approx(np.hypot(11, 15))
    assert res.counters.collision_checks == 1
    assert res.diagnostics["planner_time_s"] > 0
    assert 0 < res.diagnostics["round_trip_s"] < 5
    assert validate_mission(tiny_grid(), THROUGH_GAP, legs_of(res)).valid


def test_example_fails_a_leg_through_a_wall_and_goes_on():
    planner = CommandPlanner("straight-line", [str(EXAMPLE)], ROOT)  # runs by its shebang
    res = plan(planner, THROUGH_WALL)
    assert res.status == STATUS_FAILED and res.failure_reason == "no_straight_path"
    assert [leg.success for leg in res.legs] == [False, True]
    assert np.isnan(res.legs[0].length) and res.legs[0].failure_reason == "no_straight_path"
    report = validate_mission(tiny_grid(), THROUGH_WALL, legs_of(res))
    assert report.goal_mismatches == 1 and report.collision_cells == 0


def test_example_is_executable_with_a_shebang():
    assert os.access(EXAMPLE, os.X_OK)
    assert EXAMPLE.read_text().startswith("#!/usr/bin/env python3\n")


@given(*(st.integers(0, 9),) * 4)
@settings(max_examples=200)
def test_example_segment_check_touches_the_validators_cells(r0, c0, r1, c1):
    sys.path.insert(0, str(EXAMPLE.parent))
    try:
        from straight_line_planner import segment_free
    finally:
        sys.path.pop(0)
    cells = segment_cells(r0, c0, r1, c1)
    for blocked in cells.tolist():
        free = np.ones((10, 10), dtype=bool)
        free[tuple(blocked)] = False
        assert not segment_free(free, (r0, c0), (r1, c1))
    free = np.zeros((10, 10), dtype=bool)
    free[cells[:, 0], cells[:, 1]] = True
    assert segment_free(free, (r0, c0), (r1, c1))


# --- the request ------------------------------------------------------------------------------


def requests(log: Path) -> list[dict]:
    return [json.loads(line) for line in log.read_text().splitlines()]


def test_request_fields_map_file_and_warm_up(fake, tmp_path):
    log = tmp_path / "requests.jsonl"
    planner = CommandPlanner("fake", fake("cheat", log), tmp_path)
    grid = tiny_grid()
    plan(planner, THROUGH_WALL, grid=grid, deadline_s=7.0, ceiling=30)
    warm, req = requests(log)
    assert warm["poses"] == [[0, 0]] and warm["map"]["height"] == warm["map"]["width"] == 1
    assert req["protocol"] == 1
    assert req["poses"] == THROUGH_WALL.tolist()
    assert req["node_ceiling"] is None  # not honoured: not sent
    assert 6.0 < req["deadline_s"] <= 7.0
    assert isinstance(req["seed"], int) and 0 <= req["seed"] < 2**63
    path = Path(req["map"]["path"])
    assert path.is_absolute() and path.suffix == ".npy"
    assert (req["map"]["height"], req["map"]["width"]) == grid.shape
    arr = np.load(path)
    assert arr.dtype == bool and np.array_equal(arr, grid.free)
    command.shutdown()
    assert not path.exists()


def test_ceiling_is_sent_only_when_honoured(fake, tmp_path):
    log = tmp_path / "requests.jsonl"
    planner = CommandPlanner("fake", fake("cheat", log), tmp_path, honours_ceiling=True)
    assert planner.honours_ceiling and not CommandPlanner.honours_ceiling
    plan(planner, THROUGH_GAP, ceiling=30)
    plan(planner, THROUGH_GAP, ceiling=None)
    assert [r["node_ceiling"] for r in requests(log)[1:]] == [30, None]


def test_same_rng_seed_gives_the_same_request(fake, tmp_path):
    log = tmp_path / "requests.jsonl"
    for _ in range(2):  # a fresh planner per run, as the runner makes them
        plan(CommandPlanner("fake", fake("cheat", log), tmp_path), THROUGH_WALL, seed=11)
    plan(CommandPlanner("fake", fake("cheat", log), tmp_path), THROUGH_WALL, seed=12)
    reqs = [r for r in requests(log) if len(r["poses"]) > 1]
    for r in reqs:
        r.pop("deadline_s")
    assert reqs[0] == reqs[1]
    assert reqs[2]["seed"] != reqs[0]["seed"]


# --- lifecycle --------------------------------------------------------------------------------


def test_one_program_per_argv_and_cwd_kept_across_missions(fake, tmp_path):
    sub = tmp_path / "sub"
    sub.mkdir()
    a = plan(CommandPlanner("a", fake("cheat"), tmp_path), THROUGH_GAP)
    b = plan(CommandPlanner("b", fake("cheat"), tmp_path), THROUGH_GAP)
    c = plan(CommandPlanner("c", fake("cheat"), sub), THROUGH_GAP)
    assert a.diagnostics["pid"] == b.diagnostics["pid"] != c.diagnostics["pid"]
    assert a.diagnostics["program_fresh"] and not b.diagnostics["program_fresh"]
    assert a.diagnostics["cwd"] == str(tmp_path.resolve())
    assert c.diagnostics["cwd"] == str(sub.resolve())
    assert command.live_programs() == 2
    command.shutdown()
    assert command.live_programs() == 0
    assert gone(a.diagnostics["pid"]) and gone(c.diagnostics["pid"])


def test_prepare_starts_the_program_before_the_first_mission(fake, tmp_path):
    planner = CommandPlanner("fake", fake("cheat"), tmp_path)
    planner.prepare()
    assert command.live_programs() == 1
    assert not plan(planner, THROUGH_GAP).diagnostics["program_fresh"]


def test_program_dies_with_a_killed_worker(tmp_path):
    """A worker killed by SIGKILL runs no exit hook: stdin EOF ends the program."""
    worker = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(f"""
            import sys, time, numpy as np
            from mira.grid.occupancy import OccupancyGrid
            from mira.planners.base import Budget
            from mira.planners.command import CommandPlanner
            p = CommandPlanner("x", [sys.executable, {str(EXAMPLE)!r}], ".")
            g = OccupancyGrid(np.ones((4, 4), dtype=bool))
            r = p.plan_mission(g, np.array([[0, 0], [3, 3]]), np.random.default_rng(0),
                               Budget(), time.perf_counter() + 30)
            print(r.status, flush=True)
            time.sleep(60)
        """)], stdout=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        assert worker.stdout.readline().strip() == STATUS_OK
        kids = Path(f"/proc/{worker.pid}/task/{worker.pid}/children").read_text().split()
        assert len(kids) == 1
        os.kill(worker.pid, signal.SIGKILL)
        worker.wait(timeout=5)
        assert gone(int(kids[0]))
    finally:
        worker.kill()
        worker.wait()


def test_map_updates_are_refused(fake, tmp_path):
    planner = CommandPlanner("fake", fake("cheat"), tmp_path)
    with pytest.raises(ValueError, match="does not accept map updates"):
        planner.plan_mission(tiny_grid(), THROUGH_GAP, np.random.default_rng(0), Budget(),
                             time.perf_counter() + 5, updates=[MapUpdate(0, np.zeros((0, 2)))])


def test_a_program_that_cannot_start_is_bad_input(tmp_path):
    planner = CommandPlanner("nope", ["./no_such_planner", "--flag"], tmp_path)
    with pytest.raises(InputError, match="no_such_planner"):
        plan(planner, THROUGH_GAP)
    with pytest.raises(InputError, match="names no program"):
        CommandPlanner("empty", [], tmp_path)


# --- judged as delivered ----------------------------------------------------------------------


def test_a_cheating_program_is_not_validated(fake, tmp_path):
    res = plan(CommandPlanner("cheat", fake("cheat"), tmp_path), THROUGH_WALL)
    assert res.status == STATUS_OK  # what the program claims
    assert legs_of(res)[0].tolist() == THROUGH_WALL[:2].tolist()  # no shortcut, no repair
    assert res.counters.collision_checks == 4  # known counters copied, unknown ignored
    report = validate_mission(tiny_grid(), THROUGH_WALL, legs_of(res))
    assert not report.valid and report.collision_cells > 0


def test_a_failed_leg_is_a_failed_mission(fake, tmp_path):
    res = plan(CommandPlanner("f", fake("failed-leg"), tmp_path), THROUGH_WALL)
    assert res.status == STATUS_FAILED and res.failure_reason == "no_path"
    assert [leg.success for leg in res.legs] == [False, True]
    assert res.legs[1].length == pytest.approx(11.0)


# --- timeouts, hangs, crashes and protocol errors ---------------------------------------------


def test_a_slow_program_times_out_and_is_restarted(fake, tmp_path):
    planner = CommandPlanner("slow", fake("slow:0.8"), tmp_path)
    first = plan(planner, THROUGH_GAP)  # two poses: answers at once
    t0 = time.perf_counter()
    late = plan(planner, THROUGH_WALL, deadline_s=0.5)  # three poses: sleeps 0.8 s
    took = time.perf_counter() - t0
    assert late.status == STATUS_TIMEOUT and late.failure_reason == REASON_DEADLINE
    assert late.legs == [] and late.diagnostics["late_by_s"] > 0
    assert 0.75 < took < 0.5 + grace_s(0.5)
    assert command.live_programs() == 0
    after = plan(planner, THROUGH_GAP)
    assert after.status == STATUS_OK and after.diagnostics["program_fresh"]
    assert after.diagnostics["pid"] != first.diagnostics["pid"]
    assert gone(first.diagnostics["pid"])


def test_a_mission_past_its_deadline_is_not_sent(fake, tmp_path):
    planner = CommandPlanner("fake", fake("cheat"), tmp_path)
    res = plan(planner, THROUGH_GAP, deadline_s=-1.0)
    assert res.status == STATUS_TIMEOUT and res.diagnostics["request_sent"] is False


def test_a_hanging_program_is_killed_after_the_grace_and_times_out(fake, tmp_path):
    planner = CommandPlanner("hang", fake("hang"), tmp_path)
    planner.prepare()
    pid = command._PROGRAMS[planner.key].pid
    t0 = time.perf_counter()
    res = plan(planner, THROUGH_GAP, deadline_s=0.3)
    waited = time.perf_counter() - t0
    assert res.status == STATUS_TIMEOUT and res.failure_reason == REASON_DEADLINE
    assert res.legs == [] and res.diagnostics["answered"] is False
    assert waited >= 0.3 + grace_s(0.3) - 0.05  # it awaited a late answer through the grace
    assert res.diagnostics["killed_after_s"] == pytest.approx(0.3 + grace_s(0.3), abs=0.05)
    assert gone(pid)
    assert command.live_programs() == 0
    after = plan(CommandPlanner("hang", fake("hang"), tmp_path), np.array([[2, 2]]))
    assert after.status == STATUS_OK and after.diagnostics["program_fresh"]  # a new program


def test_grace_is_the_deadline_clamped_to_one_to_five_seconds():
    assert [grace_s(d) for d in (0.1, 1.0, 3.0, 60.0)] == [1.0, 1.0, 3.0, 5.0]


def test_a_crashing_program_raises_naming_it_with_its_stderr(fake, tmp_path):
    planner = CommandPlanner("crash", fake("crash"), tmp_path)
    with pytest.raises(PlannerProgramError) as info:
        plan(planner, THROUGH_GAP)
    msg = str(info.value)
    assert "fake_planner.py crash' exited with code 3 before answering" in msg
    assert "boom: the planner fell over" in msg
    assert command.live_programs() == 0


@pytest.mark.parametrize("mode, problem", [
    ("garbage", "a line that is not valid JSON"),
    ("wrong-legs", "1 legs for a mission of 2"),
    ("ok-empty", "status ok with an empty leg 2"),
    ("float-cells", "leg 1 that is not a list of \\[row, col\\] integer pairs"),
    ("bad-status", "an unknown status 'great'"),
])
def test_protocol_errors_raise_and_the_next_mission_restarts(fake, tmp_path, mode, problem):
    planner = CommandPlanner(mode, fake(mode), tmp_path)
    planner.prepare()
    pid = command._PROGRAMS[planner.key].pid
    with pytest.raises(PlannerProgramError, match=f"planner program .*{mode}' answered {problem}"):
        plan(planner, THROUGH_WALL)
    assert gone(pid)
    assert command.live_programs() == 0
    planner.prepare()  # the next mission starts a new program
    assert command._PROGRAMS[planner.key].pid != pid


def test_output_after_the_response_is_an_error_on_the_next_mission(fake, tmp_path):
    planner = CommandPlanner("extra", fake("extra-line"), tmp_path)
    assert plan(planner, THROUGH_GAP).status == STATUS_OK
    time.sleep(0.2)  # detection is best effort: the stray line must have arrived
    with pytest.raises(PlannerProgramError, match="wrote to stdout after its previous"):
        plan(planner, THROUGH_GAP)


def test_a_chatty_stderr_does_not_block(fake, tmp_path):
    planner = CommandPlanner("chatty", fake("chatty"), tmp_path)
    for _ in range(10):  # 1 MB of stderr, far beyond a pipe's buffer
        assert plan(planner, THROUGH_GAP).status == STATUS_OK
