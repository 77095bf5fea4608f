"""A Dask campaign survives a lost worker: one of two worker processes is SIGKILLed while it
runs a key, after it returned records; the campaign still records every key exactly once,
with no `error` record, and `mira validate` is clean."""

from __future__ import annotations

import os
import signal
import threading

import pytest
from _cli import run

import mira.run.campaign as campaign_mod
from mira.campaign.manifest import load_manifest
from mira.records.parts import read_records
from mira.records.schema import records_dir
from mira.run.campaign import run_campaign
from mira.run.tasks import RUN_DELAY_ENV

distributed = pytest.importorskip("distributed")

KILL_AFTER = 6
"""Records the runner has received when one worker is killed."""
DEFINITION = """\
title: "Dask worker loss"
factor: algorithm
protocol: {deadline_s: 60, par_factor: 2, seeds_per_unit: 4, resamples: 50}
maps:
  families:
    rooms: [101]
missions: {patterns: [random], n_targets: 3, per_map: 2, seed_base: 0}
seeds: 4
conditions:
  - label: core
    node_ceiling: 120
    algorithms: [astar, prm]
"""
"""1 map x 2 missions x 4 seeds x 2 fast planners = 16 run keys."""


class WorkerKiller:
    """Told of every record the runner gets: once KILL_AFTER arrived, SIGKILL the process of
    a worker that has returned records and is running a task (pids asked of the workers)."""

    def __init__(self, client: distributed.Client) -> None:
        self.client = client
        self.pids: dict[str, int] = client.run(os.getpid)
        self.seen = 0
        self.returned: set[int] = set()
        self.killed: tuple[str, int, int] | None = None
        """(worker address, pid, tasks it was processing) of the killed worker."""
        self._lock = threading.Lock()

    def observe(self, records: list[dict]) -> None:
        with self._lock:
            self.seen += len(records)
            self.returned.update(r["worker_pid"] for r in records)
            if self.killed is not None or self.seen < KILL_AFTER:
                return
            busy = {w: len(keys) for w, keys in self.client.processing().items()
                    if keys and self.pids.get(w) in self.returned}
            if not busy:
                return  # try again at the next record
            address = sorted(busy)[0]
            os.kill(self.pids[address], signal.SIGKILL)
            self.killed = (address, self.pids[address], busy[address])


def test_a_campaign_survives_a_worker_killed_mid_run(tmp_path, monkeypatch, capsys):
    dirs = ["--experiments-dir", tmp_path / "experiments", "--manifests-dir",
            tmp_path / "manifests", "--results-dir", tmp_path / "results"]
    (tmp_path / "experiments").mkdir()
    (tmp_path / "experiments" / "loss.yaml").write_text(DEFINITION)
    code, out, err = run(["freeze", "loss", *dirs[:4]], capsys)
    assert code == 0, err
    manifest = load_manifest(tmp_path / "manifests" / "loss")
    assert len(manifest.runs) == 16
    monkeypatch.setenv(RUN_DELAY_ENV, "0.2")  # every run takes a while: a worker is busy
    writer_add = campaign_mod.PartWriter.add
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        killer = WorkerKiller(client)
        assert len(killer.pids) == 2

        def add(self, records):
            writer_add(self, records)
            killer.observe(records)

        monkeypatch.setattr(campaign_mod.PartWriter, "add", add)
        summary = run_campaign(manifest, tmp_path / "results", backend="dask",
                               address=cluster.scheduler_address, progress=False,
                               measure_memory=False)
    assert killer.killed is not None, "no worker was killed: the test proved nothing"
    _, pid, busy = killer.killed
    assert busy >= 1
    rows = read_records(records_dir(tmp_path / "results", "loss"),
                        ["run_key", "status", "worker_pid"]).to_pylist()
    keys = [r["run_key"] for r in rows]
    assert len(keys) == len(set(keys)), "a run key recorded twice"
    assert sorted(keys) == sorted({r.run_key for r in manifest.runs})
    assert summary.ran == len(keys) and summary.errors == 0
    assert not [r for r in rows if r["status"] == "error"], "a lost worker made error records"
    assert any(r["worker_pid"] == pid for r in rows)  # it had recorded runs before it died
    code, out, err = run(["validate", "loss", *dirs], capsys)
    assert code == 0, out + err
