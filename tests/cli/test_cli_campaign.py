"""The campaign commands as a user drives them: list, freeze, validate, run, maps export."""

import shutil
from pathlib import Path

import pytest
from _cli import run

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def dirs(tmp_path):
    exp = tmp_path / "experiments"
    shutil.copytree(REPO / "experiments", exp)
    return {"--experiments-dir": exp, "--manifests-dir": tmp_path / "manifests",
            "--results-dir": tmp_path / "results"}


def _opts(dirs, *names):
    out = []
    for n in names:
        out += [n, dirs[n]]
    return out


def test_list_shows_the_papers_counts(capsys):
    code, out, _ = run(["list", "--experiments-dir", REPO / "experiments"], capsys)
    assert code == 0
    lines = {line.split()[0]: line for line in out.splitlines()[1:]}
    assert "50,400" in lines["exp1"] and "27,648" in lines["exp2"] and "864" in lines["exp9"]


def test_freeze_validate_run_validate_export(capsys, dirs, tmp_path):
    m, e, r = "--manifests-dir", "--experiments-dir", "--results-dir"
    code, out, _ = run(["freeze", "smoke", *_opts(dirs, e, m)], capsys)
    assert code == 0 and "64 run keys" in out
    code, out, _ = run(["validate", "smoke", *_opts(dirs, e, m, r)], capsys)
    assert code == 0 and "no results yet" in out and "warning" in out
    code, out, _ = run(["run", "smoke", "--jobs", "2", "--no-memory", *_opts(dirs, e, m, r)],
                       capsys)
    assert code == 0 and "64 runs done" in out
    code, out, _ = run(["run", "smoke", *_opts(dirs, e, m, r)], capsys)
    assert code == 0 and "0 runs done, 64 already recorded" in out
    code, out, _ = run(["validate", "smoke", *_opts(dirs, e, m, r)], capsys)
    assert code == 0 and "clean: manifest and results" in out
    code, out, _ = run(["maps", "export", "smoke", "--out", tmp_path / "maps",
                        *_opts(dirs, e, m)], capsys)
    assert code == 0 and len(list((tmp_path / "maps").glob("*.map"))) == 4


def test_committed_manifests_match_their_definitions(capsys):
    for exp in ("exp9", "smoke", "smoke-exp2", "smoke-exp5", "smoke-exp8", "movingai",
                "smoke-movingai", "exp1-anytime", "exp4-anytime"):
        code, out, _ = run(["validate", exp, "--experiments-dir", REPO / "experiments",
                            "--manifests-dir", REPO / "manifests", "--results-dir",
                            REPO / "no-such-results"], capsys)
        assert code == 0, out


def test_tampered_manifest_is_refused_by_run_and_reported_by_validate(capsys, dirs):
    m, e, r = "--manifests-dir", "--experiments-dir", "--results-dir"
    run(["freeze", "smoke", *_opts(dirs, e, m)], capsys)
    runs = dirs[m] / "smoke" / "runs.parquet"
    data = bytearray(runs.read_bytes())
    data[len(data) // 2] ^= 0xFF
    runs.write_bytes(bytes(data))
    code, _, err = run(["run", "smoke", *_opts(dirs, e, m, r)], capsys)
    assert code == 2 and "runs.parquet" in err and len(err.strip().splitlines()) == 1
    assert not (dirs[r] / "smoke").exists()
    code, out, _ = run(["validate", "smoke", *_opts(dirs, e, m, r)], capsys)
    assert code == 1 and "runs.parquet" in out


@pytest.mark.parametrize(("content", "needle"), [
    ("title: [unclosed\n", "line"),
    ("title: x\nfactor: y\nbogus: 1\n", "bogus"),
])
def test_malformed_definitions_exit_2_and_write_nothing(capsys, dirs, content, needle):
    (dirs["--experiments-dir"] / "broken.yaml").write_text(content)
    code, _, err = run(["run", "broken", *_opts(dirs, "--experiments-dir", "--manifests-dir",
                                                 "--results-dir")], capsys)
    assert code == 2 and "broken.yaml" in err and needle in err
    assert not dirs["--manifests-dir"].exists() and not dirs["--results-dir"].exists()


def test_unknown_experiment_or_algorithm_exit_2(capsys, dirs):
    opts = _opts(dirs, "--experiments-dir", "--manifests-dir", "--results-dir")
    code, _, err = run(["run", "exp42", *opts], capsys)
    assert code == 2 and "exp42" in err
    code, _, err = run(["run", "smoke", "--algorithms", "prm,nope", *opts], capsys)
    assert code == 2 and "nope" in err
    assert not dirs["--results-dir"].exists()


def test_own_study_names_the_paper_analysis_it_uses(capsys, dirs):
    exp = dirs["--experiments-dir"]
    text = (exp / "smoke.yaml").read_text()
    (exp / "my-study.yaml").write_text("analysis: exp9\n" + text)
    (exp / "no-analysis.yaml").write_text(text)
    opts = _opts(dirs, "--experiments-dir", "--manifests-dir", "--results-dir")
    for name in ("my-study", "no-analysis"):
        code, _, _ = run(["run", name, "--no-memory", *opts], capsys)
        assert code == 0
    code, out, _ = run(["analyze", "my-study", "--resamples", "200", *opts], capsys)
    assert code == 0 and "table3_topology_success" in out
    code, _, err = run(["analyze", "no-analysis", *opts], capsys)
    assert code == 2 and "analysis: exp9" in err
