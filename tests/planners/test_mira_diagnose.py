"""MIRA-PRM diagnosis (spec 7.3) and marginal-gain cooldown (spec 7.5) on hand-built cases."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mira.planners.mira_prm.diagnose import (
    DiagnoseConfig,
    Diagnosis,
    diagnose,
    gains_below,
    point_polyline_distance,
)

# h = 2; nodes at both ends of a 12-cell row; samples at columns 1, 3, 7, 11 of row 0.
SAMPLES = np.array([[0, 1], [0, 3], [0, 7], [0, 11]], dtype=np.int64)
NODES = np.array([[0, 0], [0, 12]], dtype=np.float64)
# A U-shaped path dipping to row 2: length 2 + 12 + 2 = 16 against a 12-cell guide.
PATH = np.array([[0, 0], [2, 0], [2, 12], [0, 12]], dtype=np.float64)


def _ok(**kw):
    args = dict(success=True, raw_path=PATH, raw_length=16.0, guide_length=12.0,
                expansions=4, n_nodes=10)
    args.update(kw)
    return diagnose(SAMPLES, NODES, 2.0, **args)


def test_hand_computed_components():
    d = _ok()
    # dn = 1, 3, 5, 1 -> delta = 0.5, 1.5, 2.5, 0.5
    np.testing.assert_allclose(d.delta, [0.5, 1.5, 2.5, 0.5])
    assert d.support == pytest.approx(1.25)
    assert d.unsupported_fraction == pytest.approx(0.5)
    # sorted delta [0.5, 0.5, 1.5, 2.5]; q0.9 at position 2.7 -> 1.5 + 0.7 = 2.2
    assert d.support_excess == pytest.approx(1.2)
    assert d.severe
    assert d.detour == pytest.approx(16 / 12 - 1)
    # distance to the U: 1 (vertical leg), 2, 2 (bottom), 1 -> mean 1.5 / h
    np.testing.assert_allclose(d.path_dist, [1, 2, 2, 1])
    assert d.deviation == pytest.approx(0.75)
    assert d.search_load == pytest.approx(0.4)
    expected = 0.20 * 0.625 + 0.25 * 0.5 + 0.25 * 1.0 + 0.20 * 0.375 + 0.10 * 0.8
    assert d.score == pytest.approx(expected) == pytest.approx(0.655)
    assert d.success and d.raw_length == 16.0


def test_support_clip_and_not_severe():
    # far nodes: delta clipped at 3 in S; a single near node keeps q0.9 below 2
    nodes = np.array([[0, 0]], dtype=np.float64)
    samples = np.array([[0, 1], [0, 2], [0, 3], [0, 20]])
    d = diagnose(samples, nodes, 10.0, success=True, raw_path=nodes, raw_length=0.0,
                 guide_length=5.0, expansions=0, n_nodes=1)
    np.testing.assert_allclose(d.delta, [0.1, 0.2, 0.3, 2.0])
    assert d.support == pytest.approx(0.65)
    assert d.unsupported_fraction == pytest.approx(0.25)
    q90 = np.quantile([0.1, 0.2, 0.3, 2.0], 0.9)
    assert d.support_excess == pytest.approx(q90 - 1.0)
    assert not d.severe
    assert d.detour == 0.0  # shorter than the guide -> clipped at 0
    d3 = diagnose(np.array([[0, 100]]), nodes, 10.0, success=True, raw_path=nodes,
                  raw_length=1.0, guide_length=1.0, expansions=0, n_nodes=1)
    assert d3.support == pytest.approx(3.0)  # delta 10 clipped at support_cap


def test_failure_caps():
    cfg = DiagnoseConfig()
    d = _ok(success=False, raw_path=None, raw_length=math.inf)
    assert d.detour == cfg.dt_cap and d.deviation == cfg.dev_cap
    assert np.all(np.isinf(d.path_dist)) and len(d.path_dist) == len(SAMPLES)
    expected = 0.20 * 0.625 + 0.25 * 0.5 + 0.25 + 0.20 + 0.10 * 0.8
    assert d.score == pytest.approx(expected)
    assert not d.success


def test_no_samples():
    empty = np.zeros((0, 2), dtype=np.int64)
    d = diagnose(empty, NODES, 2.0, success=True, raw_path=PATH, raw_length=16.0,
                 guide_length=12.0, expansions=1, n_nodes=2)
    assert (d.support, d.unsupported_fraction, d.support_excess, d.deviation) == (0, 0, 0, 0)
    assert not d.severe and d.delta.shape == (0,) and d.path_dist.shape == (0,)
    assert d.score == pytest.approx(0.25 * 1.0 + 0.10 * 1.0)
    f = diagnose(empty, NODES, 2.0, success=False, raw_path=None, raw_length=math.inf,
                 guide_length=0.0, expansions=7, n_nodes=2)
    assert f.deviation == DiagnoseConfig().dev_cap and f.detour == DiagnoseConfig().dt_cap


def test_repeat_call_and_success_needs_path():
    d = diagnose(SAMPLES, NODES, 2.0, success=True, raw_path=PATH, raw_length=16.0,
                 guide_length=12.0, expansions=4, n_nodes=10)
    np.testing.assert_allclose(d.delta, _ok().delta)
    with pytest.raises(ValueError):
        _ok(raw_path=None)


def _brute(points, poly):
    out = []
    for p in points:
        best = math.inf
        if len(poly) == 1:
            best = math.dist(p, poly[0])
        for a, b in zip(poly[:-1], poly[1:], strict=True):
            ab = (b[0] - a[0], b[1] - a[1])
            den = ab[0] ** 2 + ab[1] ** 2
            t = 0.0 if den == 0 else ((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / den
            t = min(1.0, max(0.0, t))
            q = (a[0] + t * ab[0], a[1] + t * ab[1])
            best = min(best, math.dist(p, q))
        out.append(best)
    return np.array(out)


coords = st.tuples(st.integers(-20, 20), st.integers(-20, 20))


@settings(max_examples=60)
@given(st.lists(coords, min_size=0, max_size=8), st.lists(coords, min_size=1, max_size=7))
def test_point_polyline_distance_matches_brute(points, poly):
    pts = np.array(points, dtype=np.float64).reshape(-1, 2)
    pl = np.array(poly, dtype=np.float64)
    np.testing.assert_allclose(point_polyline_distance(pts, pl), _brute(points, poly),
                               atol=1e-9)


def test_point_polyline_distance_empty_polyline():
    assert np.all(np.isinf(point_polyline_distance(np.ones((3, 2)), np.zeros((0, 2)))))


def _diag(success: bool, raw_length: float, score: float) -> Diagnosis:
    z = np.zeros(0)
    return Diagnosis(0, 0, 0, False, 0, 0, 0, score, z, z, success, raw_length)


@pytest.mark.parametrize(
    ("prev", "cur", "expected"),
    [
        (_diag(True, 100.0, 0.50), _diag(True, 99.5, 0.49), True),  # gL 0.005, gS 0.01
        (_diag(True, 100.0, 0.50), _diag(True, 100.0, 0.60), True),  # worse: negative gains
        (_diag(True, 100.0, 0.50), _diag(True, 98.0, 0.49), False),  # gL 0.02
        (_diag(True, 100.0, 0.50), _diag(True, 99.5, 0.45), False),  # gS 0.05
        (_diag(False, math.inf, 0.90), _diag(True, 99.0, 0.89), False),
        (_diag(True, 100.0, 0.50), _diag(False, math.inf, 0.50), False),
        (_diag(False, math.inf, 0.90), _diag(False, math.inf, 0.90), False),
    ],
)
def test_gains_below(prev, cur, expected):
    assert gains_below(prev, cur, DiagnoseConfig()) is expected
