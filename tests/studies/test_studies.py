"""Studies are plug-ins of the analysis framework: the paper's Exp.1-9 register through the
entry-point group `mira.analyses` like a user's own (examples/my_study.py)."""

from __future__ import annotations

import sys
from importlib import metadata
from pathlib import Path

import pandas as pd
import pytest

from mira.analysis import analyze as A
from mira.errors import InputError

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
PAPER = ("exp1", "exp2", "exp3", "exp4", "exp5", "exp6", "exp7", "exp8", "exp9", "movingai")


def test_the_paper_study_registers_every_experiment_through_entry_points():
    names = {ep.name: ep.value for ep in metadata.entry_points(group=A.ANALYSIS_GROUP)}
    for name in PAPER:
        assert names[name].startswith("mira.studies.paper."), name
        assert callable(A.get_analysis(name))
    assert set(A.BUILT_IN) == {"compare", "scenarios", "movingai-scen"}


def test_a_study_of_your_own_runs_through_the_same_group(monkeypatch, tmp_path):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    ep = metadata.EntryPoint("success-by-map", "my_study:analyze_success_by_map",
                             A.ANALYSIS_GROUP)
    monkeypatch.setattr(A, "_entry_points", lambda: {"success-by-map": ep})
    records = pd.DataFrame({"map_id": ["a", "a", "b", "b"],
                            "algorithm": ["prm", "mira-prm", "prm", "mira-prm"],
                            "validated": [True, True, False, True]})
    result = A.analyze("success-by-map", records, out_dir=tmp_path)
    table = result.tables[0].frame.set_index(["map_id", "algorithm"])
    assert table.loc[("b", "PRM"), "success_pct"] == 0.0
    assert table.loc[("b", "MIRA-PRM"), "success_pct"] == 100.0
    assert (tmp_path / "tables" / "success_by_map.csv").exists()
    sys.modules.pop("my_study", None)


def test_an_unknown_or_broken_analysis_is_one_clear_error(monkeypatch):
    with pytest.raises(InputError, match="analysis of nope is not implemented yet"):
        A.get_analysis("nope")
    ep = metadata.EntryPoint("broken", "no_such_module_here:f", A.ANALYSIS_GROUP)
    monkeypatch.setattr(A, "_entry_points", lambda: {"broken": ep})
    with pytest.raises(InputError, match="entry point no_such_module_here:f .* does not load"):
        A.get_analysis("broken")
