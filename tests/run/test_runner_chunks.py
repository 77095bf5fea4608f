"""The runner's chunks: sized by the runs' measured times, cut by a time budget in the worker
(the runs not started go back to the runner), one pickled context per map cached by the
workers; whatever the chunking, every key is recorded once with the same content."""

from __future__ import annotations

import functools
import pickle
from collections import deque
from pathlib import Path

import pytest
from test_runner import EXPERIMENT, content, keys_on_disk, small_manifest

import mira.run.campaign as campaign_mod
import mira.run.tasks as tasks_mod
from mira.records.parts import part_files
from mira.records.schema import records_dir
from mira.run.campaign import run_campaign
from mira.run.tasks import (
    MAX_CHUNK_RUNS,
    ChunkSizer,
    FaultHooks,
    TaskFactory,
    run_task,
    task_context,
)


@pytest.fixture(scope="module")
def manifest():
    return small_manifest()


@pytest.fixture(scope="module")
def reference(manifest, tmp_path_factory) -> dict:
    """Records of the campaign with one run per task, in this process."""
    out = tmp_path_factory.mktemp("one-per-task")
    run_campaign(manifest, out, jobs=1, progress=False, chunk_size=1, measure_memory=False)
    return content(out)


def _ordered(manifest):
    return deque(sorted(manifest.runs, key=lambda r: (r.map_id, r.mission_id)))


def test_unseen_kinds_are_probed_alone_then_chunks_follow_the_estimates(manifest) -> None:
    queue = _ordered(manifest)
    sizer = ChunkSizer(2, target_s=0.5)
    first = sizer.take(queue)
    assert len(first) == 1 and sizer.budget_s == 1.0  # nothing measured yet: a probe
    for run in manifest.runs:
        sizer._median[sizer._kind(run)] = 0.01  # every kind measured at 10 ms
    chunk = sizer.take(queue)
    assert len(chunk) > 1 and len({r.map_id for r in chunk}) == 1  # never across maps
    assert sum(sizer.estimate(r) for r in chunk) <= 0.5 + 1e-9
    sizer.observe(chunk, [5.0] * len(chunk))  # a slow kind: its estimate follows the median
    assert sizer.estimate(chunk[0]) == 5.0
    assert len(sizer.take(deque(chunk))) == 1


def test_chunks_shrink_near_the_end_and_are_capped() -> None:
    runs = small_manifest(seeds=40).runs
    sizer = ChunkSizer(2, target_s=0.5)
    for run in runs:
        sizer._median[sizer._kind(run)] = 1e-4
    many = deque(r for r in runs if r.map_id == runs[0].map_id)
    assert len(sizer.take(many)) == MAX_CHUNK_RUNS  # 0.1 ms runs: the cap binds
    for run in runs:
        sizer._median[sizer._kind(run)] = 0.02
    few = deque(list(many)[:8])  # 160 ms pending for 2 workers: 50 ms tasks, not one
    assert len(sizer.take(few)) == 2 and sizer.budget_s == pytest.approx(0.1)
    fixed = ChunkSizer(2, fixed=3)
    assert len(fixed.take(deque(runs))) == 3 and fixed.budget_s is None


def test_a_worker_returns_the_runs_its_budget_did_not_start(manifest, monkeypatch) -> None:
    factory = TaskFactory(manifest)
    factory.hooks = FaultHooks(delay_s=0.1)
    runs = [r for r in manifest.runs if r.algorithm == "astar"][:6]
    result = run_task(factory.task(runs, budget_s=0.15))
    # each run sleeps 0.1 s first, so the budget has passed after two runs on any machine
    assert len(result.records) in (1, 2) and len(result.seconds) == len(result.records)
    done = [r["run_key"] for r in result.records]
    assert done + [r.run_key for r in result.left] == [r.run_key for r in runs]
    assert all(s >= 0.1 for s in result.seconds)
    first = run_task(factory.task(runs, budget_s=0.0))  # a spent budget: the first run only
    assert [r["run_key"] for r in first.records] == [runs[0].run_key]
    assert [r.run_key for r in first.left] == [r.run_key for r in runs[1:]]
    everything = run_task(factory.task(runs))  # no budget: every run
    assert len(everything.records) == len(runs) and not everything.left


def test_a_map_context_is_pickled_once_and_cached_by_the_worker(manifest) -> None:
    factory = TaskFactory(manifest)
    by_map: dict[str, list] = {}
    for r in manifest.runs:
        by_map.setdefault(r.map_id, []).append(r)
    (a, runs_a), (b, runs_b) = sorted(by_map.items())
    t1, t2 = factory.task(runs_a[:2]), factory.task(runs_a[-3:])
    assert t1.context_key == t2.context_key and t1.context_blob is t2.context_blob
    assert factory.task(runs_b[:1]).context_key != t1.context_key
    ctx = t1.context
    assert set(ctx.maps) == {a} and set(ctx.missions) == {r.mission_id for r in runs_a}
    shipped = pickle.loads(pickle.dumps(t2))  # as a worker gets it
    assert task_context(shipped) is ctx  # unpickled once per process
    tasks_mod.clear_contexts()
    assert task_context(shipped) is not ctx


@pytest.mark.parametrize("jobs", [1, 2])
def test_budget_cuts_keep_every_key_once_with_the_same_records(manifest, reference, tmp_path,
                                                               monkeypatch, jobs) -> None:
    monkeypatch.setenv(tasks_mod.RUN_DELAY_ENV, "0.02")
    class Optimist(ChunkSizer):  # every run looks short: 8 per task, cut after 30 ms
        def estimate(self, run):
            return 1e-4

    small = functools.partial(Optimist, target_s=0.03, budget_s=0.03, max_runs=8)
    monkeypatch.setattr(campaign_mod, "ChunkSizer", small)
    left = []
    settle = campaign_mod._Round.settle

    def spy(self, result):
        left.extend(result.left)
        settle(self, result)

    monkeypatch.setattr(campaign_mod._Round, "settle", spy)
    summary = run_campaign(manifest, tmp_path, jobs=jobs, progress=False,
                           measure_memory=False, batch_size=7)
    assert summary.ran == len(manifest.runs) and summary.errors == 0
    assert left, "no task was cut by its budget: the test proved nothing"
    keys = keys_on_disk(tmp_path)
    assert len(keys) == len(set(keys)) == len(manifest.runs)
    assert content(tmp_path) == reference


def test_adaptive_chunks_write_large_parts(manifest, reference, tmp_path) -> None:
    summary = run_campaign(manifest, tmp_path, jobs=2, progress=False, measure_memory=False)
    assert content(tmp_path) == reference
    assert summary.parts_written == len(part_files(records_dir(Path(tmp_path), EXPERIMENT)))
    assert summary.parts_written <= 2  # 24 records: one part, unless a flush came by age
