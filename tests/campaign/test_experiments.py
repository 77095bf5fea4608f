"""Experiment definitions: the paper's counts, stable ids and order, and clear input errors."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from mira.campaign.definition import experiment_path, load_definition
from mira.campaign.expand import list_experiments, load_design
from mira.campaign.spec import SEQUENCE_PATROL
from mira.errors import InputError
from mira.grid.map_files import save_grid
from mira.grid.occupancy import OccupancyGrid

EXP_DIR = Path(__file__).resolve().parents[2] / "experiments"

COUNTS = {  # name: (run keys, expected records)
    "exp1": (50_400, 50_400),
    "exp2": (576, 27_648),
    "exp3": (25_200, 25_200),
    "exp4": (14_400, 14_400),
    "exp5": (960, 7_680),
    "exp6": (6_000, 6_000),
    "exp7": (7_920, 7_920),
    "exp8": (3_200, 3_200),
    "exp9": (864, 864),
}
SMOKE = ("smoke", "smoke-exp2", "smoke-exp5", "smoke-exp8")

BASE = {
    "title": "tiny",
    "factor": "ceiling",
    "protocol": {"deadline_s": 60, "par_factor": 2},
    "maps": {"families": {"bottleneck": [0]}},
    "missions": {"patterns": ["random"], "n_targets": [4], "per_map": 2},
    "seeds": 2,
    "algorithms": ["mira-prm", {"name": "prm", "overrides": {"n_nodes": 70}}, "hg-prm"],
    "conditions": [{"label": "ceiling-40", "node_ceiling": 40}],
}


@pytest.fixture(scope="module")
def designs():
    """Every shipped definition, loaded once."""
    return {name: load_design(name, EXP_DIR) for name in (*COUNTS, *SMOKE)}


def _write(tmp_path: Path, doc: dict | str, name: str = "bad.yaml") -> Path:
    path = tmp_path / name
    path.write_text(doc if isinstance(doc, str) else yaml.safe_dump(doc, sort_keys=False))
    return path


def _fails(path: Path, *fragments: str) -> str:
    with pytest.raises(InputError) as info:
        load_design(str(path))
    msg = str(info.value)
    assert msg.startswith(str(path)), msg
    for fragment in fragments:
        assert fragment in msg, msg
    return msg


def _variant(**changes) -> dict:
    doc = copy.deepcopy(BASE)
    doc.update(changes)
    return doc


# ------------------------------------------------------------------------------ counts


@pytest.mark.parametrize("name", list(COUNTS))
def test_paper_counts(designs, name):
    keys, records = COUNTS[name]
    design = designs[name]
    assert len(design.runs) == keys
    assert design.expected_records == records
    assert design.experiment == name


def test_development_total_matches_paper(designs):
    total = sum(designs[f"exp{i}"].expected_records for i in range(1, 9))
    assert total == 142_448


@pytest.mark.parametrize("name", SMOKE)
def test_smoke_designs_are_small(designs, name):
    assert 0 < len(designs[name].runs) <= 96


def test_smoke_is_exp9_in_miniature(designs):
    design = designs["smoke"]
    assert {m.family for m in design.maps} == {"maze", "rooms", "random"}
    assert {r.algorithm for r in design.runs} == {"mira-prm", "prm", "prm-star", "le-hg-prm"}
    assert {r.seed for r in design.runs} == {0, 1}
    for m in design.maps:
        assert sum(mis.map_id == m.map_id for mis in design.missions) == 2
    assert 48 <= len(design.runs) <= 96


def test_list_experiments_lists_every_file():
    rows = list_experiments(EXP_DIR)
    names = [r.name for r in rows]
    assert names == sorted(names)
    assert set(names) == {p.stem for p in EXP_DIR.glob("*.yaml")}
    by_name = {r.name: r for r in rows}
    for name, (keys, records) in COUNTS.items():
        assert (by_name[name].run_keys, by_name[name].records) == (keys, records)
        assert by_name[name].title.startswith(f"Exp.{name[3:]}")
    assert by_name["movingai"].run_keys == 7600 and by_name["movingai"].runtime


# --------------------------------------------------------------------- ids and determinism


@pytest.mark.parametrize("name", [*COUNTS, *SMOKE])
def test_ids_and_run_keys_unique(designs, name):
    design = designs[name]
    map_ids = [m.map_id for m in design.maps]
    mission_ids = [m.mission_id for m in design.missions]
    assert len(set(map_ids)) == len(map_ids)
    assert len(set(mission_ids)) == len(mission_ids)
    assert len({r.run_key for r in design.runs}) == len(design.runs)
    assert {r.mission_id for r in design.runs} <= set(mission_ids)


def test_readable_ids(designs):
    design = designs["exp9"]
    assert [m.map_id for m in design.maps][:5] == ["maze-s101", "maze-s102", "maze-s103",
                                                  "maze-s104", "rooms-s101"]
    assert "rooms-s101-cross-zone-6t-0" in {m.mission_id for m in design.missions}


def test_expansion_is_deterministic(designs):
    for name in ("exp1", "exp8", "exp9", "smoke-exp5"):
        assert load_design(name, EXP_DIR) == designs[name]


def test_run_order_is_condition_map_mission_algorithm_seed(designs):
    design = designs["exp1"]
    labels = [c.label for c in load_definition("exp1", EXP_DIR).conditions]
    map_pos = {m.map_id: i for i, m in enumerate(design.maps)}
    mis_pos = {m.mission_id: i for i, m in enumerate(design.missions)}
    algs = ["mira-prm", "prm", "prm-star", "prm-rebuild", "hg-prm", "le-hg-prm", "astar"]
    order = [(labels.index(r.condition), map_pos[r.map_id], mis_pos[r.mission_id],
              algs.index(r.algorithm), r.seed) for r in design.runs]
    assert order == sorted(order)


def test_run_key_depends_on_profile_overrides_and_seed(designs):
    run = designs["exp5"].runs[0]
    keys = {run.run_key,
            dataclasses.replace(run, profile="full-rebuild").run_key,
            dataclasses.replace(run, overrides='{"n0_dev":70}').run_key,
            dataclasses.replace(run, seed=run.seed + 1).run_key}
    assert len(keys) == 4


def test_expanding_exp1_is_fast():
    import time

    t0 = time.perf_counter()
    load_design("exp1", EXP_DIR)
    assert time.perf_counter() - t0 < 5.0


# ------------------------------------------------------------------- campaign specifics


def test_exp1_conditions_filter_target_counts(designs):
    for run in designs["exp1"].runs[:: 997]:
        assert run.mission_id.endswith(f"-{run.condition.split('-')[1]}t-"
                                       f"{run.mission_id.rsplit('-', 1)[1]}")
        assert run.node_ceiling is None


def test_exp2_patrol_and_sparse_roadmaps(designs):
    design = designs["exp2"]
    assert {m.n_targets for m in design.missions} == {7}
    assert all(r.sequence == SEQUENCE_PATROL and r.epochs == 6 for r in design.runs)
    overrides = {r.algorithm: r.overrides_dict() for r in design.runs}
    assert overrides == {"mira-prm": {"n0_dev": 70}, "feedback-only": {"n0_dev": 70},
                         "mission-only": {"n0_dev": 70}, "prm": {"n_nodes": 70}}


def test_exp3_exempt_planners_have_no_ceiling(designs):
    for run in designs["exp3"].runs:
        ceiling = int(run.condition.removeprefix("ceiling-"))
        if run.algorithm in ("hg-prm", "le-hg-prm"):
            assert run.node_ceiling is None
        else:
            assert run.node_ceiling == ceiling
    labels = {r.condition for r in designs["exp3"].runs}
    assert labels == {f"ceiling-{c}" for c in (40, 70, 100, 150, 250, 400)}


def test_exp4_patterns(designs):
    design = designs["exp4"]
    assert {m.map_id for m in design.maps} == {"cross-zone-s0"}
    for run in design.runs[:: 499]:
        assert f"-{run.condition}-8t-" in run.mission_id


def test_exp5_closure_before_stage_5(designs):
    design = designs["exp5"]
    assert {r.closure for r in design.runs} == {"gate-lower", "gate-upper", "pcs-aisle"}
    assert {r.closure_before_leg for r in design.runs} == {4}
    assert {r.profile for r in design.runs} == {"paper", "full-rebuild"}
    assert all(r.closure == r.condition for r in design.runs)


def test_exp6_configuration_rows(designs):
    design = designs["exp6"]
    rows = {(r.condition, r.algorithm) for r in design.runs}
    assert len(rows) == 10
    assert ("leave-one-out", "mira-prm") in rows and ("cumulative", "mira-prm") in rows
    assert {m.n_targets for m in design.missions} == {9}


def test_exp7_eleven_families(designs):
    assert len({r.algorithm for r in designs["exp7"].runs}) == 11


def test_exp8_levels(designs):
    design = designs["exp8"]
    levels = {r.condition: r.overrides_dict() for r in design.runs}
    assert len(levels) == 20
    assert all(o["n0_dev"] == 100 for o in levels.values())
    assert levels["eps=0.05"]["priors.eps"] == 0.05
    assert levels["tau0=0.275"]["tau0"] == 0.275
    assert levels["b_max=60"]["b_max_dev"] == 60
    for label, over in levels.items():
        if label.startswith("w_m="):
            w_g, w_m, w_i = over["priors.weights"]
            assert w_m == float(label[4:])
            assert w_g + w_m + w_i == pytest.approx(1.0, abs=1e-9)
            assert w_g / w_i == pytest.approx(24 / 22, rel=1e-4)


def test_exp9_core_and_resource_split(designs):
    design = designs["exp9"]
    assert design.protocol.seeds_per_unit == 5
    assert design.protocol.resamples == 20_000
    assert len(design.maps) == 12 and len(design.missions) == 48
    core = [r for r in design.runs if r.condition == "core"]
    resource = [r for r in design.runs if r.condition.startswith("resource-")]
    assert len(core) == 576 and len(resource) == 288
    assert {r.seed for r in core} == {0, 1, 2}
    for r in core:
        if r.algorithm == "le-hg-prm":
            assert r.profile == "frozen" and r.node_ceiling is None
        else:
            assert r.node_ceiling == 120
    assert {r.seed for r in resource} == {0}
    assert {r.algorithm for r in resource} == {"mira-prm", "prm", "prm-star"}
    assert {(r.condition, r.node_ceiling) for r in resource} == {("resource-72", 72),
                                                                 ("resource-168", 168)}


# ---------------------------------------------------------------------------- bad inputs


def test_base_variant_loads(tmp_path):
    design = load_design(str(_write(tmp_path, BASE, "ok.yaml")))
    assert len(design.runs) == 2 * 2 * 3
    assert {r.node_ceiling for r in design.runs if r.algorithm == "hg-prm"} == {None}


def test_malformed_yaml_names_line(tmp_path):
    path = _write(tmp_path, "title: x\nmaps: [1, 2\nseeds: 3\n")
    _fails(path, "line", "malformed YAML")


def test_duplicate_key(tmp_path):
    path = _write(tmp_path, "title: x\ntitle: y\n")
    _fails(path, "line 2", "duplicate key 'title'")


def test_unknown_top_level_key(tmp_path):
    _fails(_write(tmp_path, _variant(planners=["prm"])), "planners", "unknown key")


def test_unknown_condition_key(tmp_path):
    doc = _variant(conditions=[{"label": "a", "ceiling": 40}])
    _fails(_write(tmp_path, doc), "conditions[0].ceiling", "unknown key")


def test_missing_required_key(tmp_path):
    doc = _variant()
    del doc["seeds"]
    _fails(_write(tmp_path, doc), "seeds", "required")


def test_unknown_algorithm(tmp_path):
    doc = _variant(algorithms=["mira-prm", "dijkstra"])
    _fails(_write(tmp_path, doc), "algorithms[1]", "unknown algorithm 'dijkstra'")


def test_bad_profile(tmp_path):
    doc = _variant(algorithms=[{"name": "prm", "profile": "frozen"}])
    _fails(_write(tmp_path, doc), "algorithms[0].profile", "unknown profile 'frozen'")


def test_bad_override_name(tmp_path):
    doc = _variant(algorithms=[{"name": "mira-prm", "overrides": {"priors.epsilon": 0.1}}])
    _fails(_write(tmp_path, doc), "algorithms[0].overrides", "epsilon")


def test_bad_override_type(tmp_path):
    doc = _variant(algorithms=[{"name": "mira-prm", "overrides": {"n0_dev": "many"}}])
    _fails(_write(tmp_path, doc), "algorithms[0].overrides.n0_dev", "integer")


def test_bad_condition_override(tmp_path):
    doc = _variant(conditions=[{"label": "a", "overrides": {"mira-prm": {"tau": 0.3}}}])
    _fails(_write(tmp_path, doc), "conditions[0].overrides.mira-prm", "tau")
    doc = _variant(conditions=[{"label": "a", "overrides": {"rrt": {"eta": 3}}}])
    _fails(_write(tmp_path, doc), "conditions[0].overrides.rrt", "not run")


def test_negative_ceiling(tmp_path):
    doc = _variant(conditions=[{"label": "a"}, {"label": "b", "node_ceiling": -40}])
    _fails(_write(tmp_path, doc), "conditions[1].node_ceiling",
           "must be an integer in [1, 16,777,216]", "got -40")


@pytest.mark.parametrize("seed", [2**63, 2**64])
def test_a_seed_beyond_int64_names_its_field_and_range(tmp_path, seed):
    """Records store seeds as int64: a larger one is one clear error, not an OverflowError."""
    _fails(_write(tmp_path, _variant(seeds=[0, seed])), "seeds[1]",
           "must be an integer in [0, 9,223,372,036,854,775,807]", str(seed))


def test_the_largest_int64_seed_is_accepted(tmp_path):
    design = load_design(str(_write(tmp_path, _variant(seeds=[2**63 - 1]))))
    assert {r.seed for r in design.runs} == {2**63 - 1}


def test_unknown_closure(tmp_path):
    doc = _variant(maps={"families": {"gate-closure": [0]}},
                   missions={"patterns": ["cross-zone"], "n_targets": 8, "per_map": 1},
                   conditions=[{"label": "c", "closure": {"event": "gate-middle",
                                                          "before_leg": 4}}])
    _fails(_write(tmp_path, doc), "conditions[0].closure.event", "gate-middle", "gate-lower")
    doc["maps"] = {"families": {"bottleneck": [0]}}
    doc["conditions"][0]["closure"]["event"] = "gate-lower"
    _fails(_write(tmp_path, doc), "conditions[0].closure.event", "none")


def test_closure_leg_out_of_range(tmp_path):
    doc = _variant(maps={"families": {"gate-closure": [0]}},
                   conditions=[{"label": "c", "closure": {"event": "gate-lower",
                                                          "before_leg": 4}}])
    _fails(_write(tmp_path, doc), "conditions[0].closure.before_leg", "target count 4")


def test_unknown_family_and_pattern(tmp_path):
    _fails(_write(tmp_path, _variant(maps={"families": {"labyrinth": [0]}})),
           "maps.families.labyrinth", "unknown map family")
    doc = _variant(missions={"patterns": ["spiral"], "n_targets": 4, "per_map": 1})
    _fails(_write(tmp_path, doc), "missions.patterns[0]", "unknown pattern")


def test_bad_family_params(tmp_path):
    doc = _variant(maps={"families": {"bottleneck": {"seeds": [0], "params": {"gap": 3}}}})
    _fails(_write(tmp_path, doc), "maps.families.bottleneck.params", "gap")


def test_condition_filter_must_match_missions(tmp_path):
    doc = _variant(conditions=[{"label": "t8", "n_targets": 8}])
    _fails(_write(tmp_path, doc), "conditions[0].n_targets", "missions.n_targets")


def test_duplicate_labels_and_entries(tmp_path):
    doc = _variant(conditions=[{"label": "a"}, {"label": "a"}])
    _fails(_write(tmp_path, doc), "conditions[1]", "listed twice")
    doc = _variant(algorithms=["prm", {"name": "prm", "profile": "default"}])
    _fails(_write(tmp_path, doc), "algorithms[1]", "listed twice")


def test_conditions_need_algorithms(tmp_path):
    doc = _variant()
    del doc["algorithms"]
    _fails(_write(tmp_path, doc), "conditions[0].algorithms", "required")


def test_protocol_values(tmp_path):
    doc = _variant(protocol={"deadline_s": 0, "par_factor": 2})
    _fails(_write(tmp_path, doc), "protocol.deadline_s", "must be a number in (0, 86,400]")


# ------------------------------------------------------------------- paths and map files


def test_experiment_path(tmp_path):
    assert experiment_path("exp9", EXP_DIR) == EXP_DIR / "exp9.yaml"
    assert experiment_path(str(EXP_DIR / "exp9.yaml")) == EXP_DIR / "exp9.yaml"
    with pytest.raises(InputError, match="exp99.*choose from: .*exp9"):
        experiment_path("exp99", EXP_DIR)


def test_map_files_relative_to_the_definition(tmp_path):
    free = np.ones((40, 60), dtype=bool)
    (tmp_path / "maps").mkdir()
    save_grid(OccupancyGrid(free), tmp_path / "maps" / "open.map")
    doc = _variant(maps={"files": ["maps/open.map", {"path": "maps/open.map", "id": "open2",
                                                     "family": "empty"}]})
    design = load_design(str(_write(tmp_path, doc, "files.yaml")))
    assert [(m.map_id, m.family, m.height, m.width, m.path) for m in design.maps] == [
        ("open", "file", 40, 60, "maps/open.map"), ("open2", "empty", 40, 60, "maps/open.map")]
    doc["maps"] = {"files": ["maps/missing.map"]}
    _fails(_write(tmp_path, doc), "maps.files[0].path", "does not exist")


# ------------------------------------------------------------------- the size budget (issue 12)


@pytest.mark.parametrize(("changes", "field", "limit"), [
    ({"seeds": 1_000_000_000}, "seeds", "10,000"),
    ({"seeds": list(range(10_001))}, "seeds", "10,000"),
    ({"maps": {"size": [100_000, 100_000], "families": {"bottleneck": [0]}}}, "maps.size",
     "16,777,216"),
    ({"missions": {"patterns": ["random"], "n_targets": [5000], "per_map": 2}},
     "missions.n_targets[0]", "1,000"),
    ({"missions": {"patterns": ["random"], "n_targets": [4], "per_map": 10**9}},
     "missions.per_map", "1,000,000"),
    ({"conditions": [{"label": "c", "node_ceiling": 10**9}]}, "conditions[0].node_ceiling",
     "16,777,216"),
])
def test_definitions_beyond_the_size_budget_name_the_field_and_the_limit(tmp_path, changes,
                                                                         field, limit):
    msg = _fails(_write(tmp_path, _variant(**changes)), field, limit)
    assert "\n" not in msg


def test_run_keys_are_counted_before_they_are_built(tmp_path):
    """The attack reproduction: `seeds: 100000` silently built 3.2 million run keys."""
    doc = _variant(seeds=10_000, missions={"patterns": ["random"], "n_targets": [4],
                                           "per_map": 40})
    _fails(_write(tmp_path, doc), "conditions[0]", "1,000,000 run keys", "limits.run_keys")


def test_limits_can_be_raised_explicitly(tmp_path):
    doc = _variant(seeds=10_001, limits={"seeds": 20_000})
    design = load_design(str(_write(tmp_path, doc, "ok.yaml")))
    assert {r.seed for r in design.runs} == set(range(10_001))
    _fails(_write(tmp_path, _variant(limits={"seeds": 0})), "limits.seeds",
           "must be an integer in [1, ")
    _fails(_write(tmp_path, _variant(limits={"nodes": 5})), "limits.nodes", "unknown key")


def test_negative_clearance_is_refused(tmp_path):
    doc = _variant(missions={"patterns": ["random"], "n_targets": [4], "per_map": 2,
                             "clearance": -5})
    _fails(_write(tmp_path, doc), "missions.clearance", "must be a number in [0, ")


def test_list_shows_a_definition_it_cannot_expand_without_hiding_the_others(tmp_path):
    (tmp_path / "ok.yaml").write_text(yaml.safe_dump(BASE, sort_keys=False))
    doc = _variant(maps={"files": [{"path": "no-such-map.map", "family": "x"}]})
    (tmp_path / "needs-map.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    rows = {r.name: r for r in list_experiments(tmp_path)}
    assert rows["ok"].run_keys and not rows["ok"].problem
    assert rows["needs-map"].run_keys is None and "no-such-map.map" in rows["needs-map"].problem
