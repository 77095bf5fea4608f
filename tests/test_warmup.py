"""The workers' warm-up: each step is claimed by one worker first, every worker still runs
every step it needs (so its timings never include a compilation), and a campaign's workers
warm up only the planners its manifest runs."""

import mira.warmup as W
from mira.pipeline import ensure_manifest
from mira.run.one import manifest_planners


def _fake_steps(monkeypatch, calls: list) -> None:
    steps = [(f"s{i}", lambda i=i: calls.append(i)) for i in range(4)]
    monkeypatch.setattr(W, "_steps", lambda planners=None: steps)
    monkeypatch.setattr(W, "_warmed", set())


def test_a_worker_compiles_the_unclaimed_steps_first_then_the_rest(monkeypatch, tmp_path):
    (tmp_path / "s1").touch()  # another worker took step s1 and has compiled it
    (tmp_path / "s1.done").touch()
    monkeypatch.setenv(W.CLAIMS_ENV, str(tmp_path))
    calls: list[int] = []
    _fake_steps(monkeypatch, calls)
    W.warm_up()
    assert calls == [0, 2, 3, 1]  # s1 last: loaded from the cache the other worker filled
    assert {p.name for p in tmp_path.iterdir()} == {f"s{i}" for i in range(4)} | {
        f"s{i}.done" for i in range(4)}
    W.warm_up()  # once per process
    assert len(calls) == 4


def test_a_claim_never_done_is_compiled_after_the_wait(monkeypatch, tmp_path):
    (tmp_path / "s2").touch()  # claimed by a worker that died
    monkeypatch.setenv(W.CLAIMS_ENV, str(tmp_path))
    monkeypatch.setattr(W, "CLAIM_WAIT_S", 0.2)
    calls: list[int] = []
    _fake_steps(monkeypatch, calls)
    W.warm_up()
    assert calls == [0, 1, 3, 2]


def test_without_a_claims_folder_every_step_runs_once(monkeypatch):
    monkeypatch.delenv(W.CLAIMS_ENV, raising=False)
    calls: list[int] = []
    _fake_steps(monkeypatch, calls)
    W.warm_up()
    assert calls == [0, 1, 2, 3]


def test_the_steps_cover_every_registered_profile_or_the_ones_asked_for():
    from mira.planners.registry import REGISTRY

    n_profiles = sum(len(spec.profiles) for spec in REGISTRY.values())
    assert len(W._steps()) == 3 + n_profiles
    keys = [key for key, _ in W._steps([("prm", "default"), ("mira-prm", "paper")])]
    assert keys[:3] == ["kernels", "map-preparation", "refine-stages"]
    assert sorted(keys[3:]) == ["planner-mira-prm-paper", "planner-prm-default"]


def test_exp9_workers_warm_up_its_four_planners():
    assert manifest_planners(ensure_manifest("exp9")) == {
        ("mira-prm", "paper"), ("prm", "default"), ("prm-star", "default"),
        ("le-hg-prm", "frozen")}
