"""Machine load behind time comparisons: what each run records (`CallProbe`), the check over a
table's records (`stats.load_check`, its two thresholds) and the note it puts on the tables
that report times, in `mira analyze`'s text and in the report; records without the load
columns (written before) are never flagged. Records are built directly: small and fast."""

from __future__ import annotations

import os
from pathlib import Path

import pandas as pd
import pytest

from mira.analysis import stats as S
from mira.analysis.analyze import analyze
from mira.analysis.tables import RecordCounter, Table, reports_times, to_markdown, to_text
from mira.records.schema import CPU_COUNT, CPU_WAIT, LOAD_AVG, LOAD_FIELDS
from mira.report import ReportInputs, render_report
from mira.run import one

NOTE = "MACHINE LOAD"
MAPS = {"r1": "rooms", "r2": "rooms", "r3": "rooms", "m1": "maze", "m2": "maze", "m3": "maze"}


def records(wait: dict[str, float], load: float = 1.5, cpus: int = 2) -> pd.DataFrame:
    """Records of two algorithms on six maps x two seeds, all validated, with the given mean
    CPU wait share per algorithm (alternating +-0.01 around it), load average and CPUs."""
    rows = []
    for map_id, family in MAPS.items():
        for alg, w in wait.items():
            for seed in range(2):
                rows.append({"experiment": "t", "condition": "core", "family": family,
                             "map_id": map_id, "mission_id": f"{map_id}-0", "algorithm": alg,
                             "profile": "default", "seed": seed, "validated": True,
                             "wall_time_s": 0.010 if alg == "mira-prm" else 0.004,
                             "par2_s": 0.010 if alg == "mira-prm" else 0.004,
                             "ref_ratio": 1.05, "path_length": 50.0,
                             LOAD_AVG: load, CPU_COUNT: cpus,
                             CPU_WAIT: w + (0.01 if seed else -0.01)})
    return pd.DataFrame(rows)


def test_constant_load_gives_no_flag() -> None:
    check = S.load_check(records({"mira-prm": 0.02, "prm": 0.02}))
    assert (check.records, check.known) == (24, 24)
    assert check.wait_spread == pytest.approx(0.0) and not check.flagged
    assert "within the threshold" in check.summary()


def test_varying_load_gives_the_flag() -> None:
    check = S.load_check(records({"mira-prm": 0.60, "prm": 0.02}))
    assert check.waited and check.varied and check.flagged
    assert [arm for arm, _ in check.arm_wait] == ["prm", "mira-prm"]
    note = check.note()
    assert "0.02 (prm) to 0.60 (mira-prm), above 0.05, 0.58 apart" in note
    assert CPU_WAIT in note and "run-queue delay" in note


def test_the_threshold_is_the_stated_one() -> None:
    """Flagged when an arm's mean wait share exceeds LOAD_WAIT_MAX (which also bounds how
    far apart the arms can be); a machine loaded evenly is flagged too (its runs waited)."""
    at = S.LOAD_WAIT_MAX
    assert not S.load_check(records({"mira-prm": at - 1e-9, "prm": 0.0})).flagged
    assert S.load_check(records({"mira-prm": at + 1e-3, "prm": 0.0})).flagged
    even = S.load_check(records({"mira-prm": 0.3, "prm": 0.3}))
    assert even.flagged and even.waited and not even.varied


def test_the_load_average_counts_only_without_a_wait_share() -> None:
    """The 1-minute load average lags and counts the campaign's own workers: with wait shares
    measured (an idle run just after a busy minute: load 3.2 on 2 CPUs, wait 0.02) it does
    not flag; without them (another platform) a load above the CPUs does."""
    assert not S.load_check(records({"mira-prm": 0.02, "prm": 0.02}, load=3.2)).flagged
    frame = records({"mira-prm": 0.0, "prm": 0.0}, load=3.0, cpus=2).assign(**{CPU_WAIT: None})
    check = S.load_check(frame)
    assert check.overloaded and check.flagged and not check.waited
    assert (check.load_max, check.cpus, check.load_per_cpu) == (3.0, 2, 1.5)
    assert "reached 3.00 on 2 CPUs (1.50 per CPU, above 1" in check.note()
    assert not S.load_check(frame.assign(**{LOAD_AVG: 2.0})).flagged


@pytest.mark.parametrize("how", ["absent", "null"])
def test_records_without_load_are_unknown_and_never_flagged(how: str) -> None:
    """Records written before the load columns: absent from a frame, or null (read through
    records.io, which conforms old parts to the schema)."""
    frame = records({"mira-prm": 0.60, "prm": 0.02}, load=9.0)
    frame = (frame.drop(columns=list(LOAD_FIELDS)) if how == "absent"
             else frame.assign(**{k: None for k in LOAD_FIELDS}))
    check = S.load_check(frame)
    assert check.known == 0 and not check.flagged
    assert check.summary().startswith("not measured")


def test_the_note_goes_on_tables_that_report_times() -> None:
    flagged = RecordCounter().coverage(records({"mira-prm": 0.60, "prm": 0.02}))
    calm = RecordCounter().coverage(records({"mira-prm": 0.02, "prm": 0.02}))
    times = pd.DataFrame({"algorithm": ["prm"], "time_s": [0.004]})
    effects = pd.DataFrame({"endpoint": ["common-success time (%)"], "effect": [-150.0]})
    success = pd.DataFrame({"algorithm": ["prm"], "success_pct": [90.0]})
    assert reports_times(Table("a", "t", times)) and reports_times(Table("b", "t", effects))
    assert not reports_times(Table("c", "t", success))
    for frame in (times, effects):
        table = Table("x", "t", frame, (flagged.note(), "other note"))
        assert table.notes[-1].startswith(NOTE) and len(table.notes) == 3
        assert NOTE in to_text(table, rich=False) and NOTE in to_markdown(table)
        assert Table("y", "t", frame, (calm.note(),)).notes == (calm.note(),)
    assert Table("z", "t", success, (flagged.note(),)).notes == (flagged.note(),)
    assert flagged.note() == calm.note() == "records used: 24"  # the line itself is unchanged


@pytest.mark.parametrize("wait", [{"mira-prm": 0.02, "prm": 0.02}, {"mira-prm": 0.6, "prm": 0.02}],
                         ids=["constant", "varying"])
def test_analyze_and_report_show_the_note(tmp_path: Path, wait: dict[str, float]) -> None:
    frame = records(wait)
    result = analyze("compare", frame, out_dir=tmp_path, resamples=50)
    timed = [t for t in result.tables if reports_times(t)]
    assert timed  # the comparison reports times
    flagged = wait["mira-prm"] != wait["prm"]
    assert all(any(n.startswith(NOTE) for n in t.notes) == flagged for t in timed)
    assert (NOTE in result.text()) == flagged
    assert (NOTE in (tmp_path / "tables" / f"{timed[0].name}.md").read_text()) == flagged
    page = render_report(ReportInputs("t", "load test", "algorithm", result.tables, (),
                                      len(frame), None, 0, records=frame))
    assert (NOTE in page) == flagged
    assert "machine load" in page and (("FLAGGED" in page) == flagged)
    assert ("within the threshold" in page) != flagged


def test_the_probe_measures_the_wait_share_of_the_call(monkeypatch) -> None:
    waits, clock, loads = iter([1_000_000, 6_000_000]), iter([10.0, 10.010]), iter([1.5, 2.5])
    monkeypatch.setattr(one, "run_queue_ns", lambda: next(waits))
    monkeypatch.setattr(one.time, "perf_counter", lambda: next(clock))
    monkeypatch.setattr(one, "load_average", lambda: next(loads))
    with one.CallProbe() as probe:
        pass
    assert probe.load[CPU_WAIT] == pytest.approx(0.5)  # 5 ms of 10 ms waiting for a CPU
    assert probe.load[LOAD_AVG] == 2.5 and probe.load[CPU_COUNT] == os.cpu_count()
    assert probe.mb is None  # no memory asked


def test_run_one_records_the_load() -> None:
    from test_memory import one_run

    rec = one.run_one(*one_run(48, 64))
    assert rec["status"] == "ok" and rec[CPU_COUNT] == os.cpu_count()
    if hasattr(os, "getloadavg"):
        assert rec[LOAD_AVG] is not None and rec[LOAD_AVG] >= 0
    if one.run_queue_ns() is not None:
        assert 0 <= rec[CPU_WAIT] <= 1
