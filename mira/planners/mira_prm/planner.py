"""MIRA-PRM's ordered query loop (the paper's Algorithm 1) over a persistent roadmap.

One mission = one roadmap: mission-conditioned priors drive the initial population (mission
poses reserved), adaptive k connects it, and each leg is queried by graph A*; a query whose
diagnosis passes the evidence gate gets a small batch of evidence-aligned nodes and is
queried again, within per-segment, per-query and global budgets and a cooldown. Map updates
(closures) between legs are handled by local repair or, as the control, a full rebuild.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mira.grid.occupancy import OccupancyGrid
from mira.planners.base import (
    REASON_CEILING,
    REASON_CEILING_EXHAUSTED,
    REASON_DEADLINE,
    REASON_NO_PATH,
    REASON_UNREACHABLE,
    STATUS_FAILED,
    Budget,
    Counters,
    LegResult,
    MapUpdate,
    MissionResult,
    TimeBreakdown,
    failed_leg,
    mission_status,
    past,
)
from mira.planners.graph.roadmap import Query, Roadmap, RoadmapView
from mira.planners.mira_prm.config import MiraConfig
from mira.planners.mira_prm.diagnose import Diagnosis, diagnose, gains_below
from mira.planners.mira_prm.fields import edt_sq, mark_near
from mira.planners.mira_prm.guides import Guide, guide_samples, mission_guides
from mira.planners.mira_prm.placement import guide_chain
from mira.planners.mira_prm.refine import evidence_aligned_refine
from mira.planners.mira_prm.repair import apply_update
from mira.planners.mira_prm.sampler import MissionPriors, build_mission_priors
from mira.planners.prm import prm_star_k, run_leg_query, unique_poses


@dataclass
class PairState:
    """Per unordered pose pair: visits, refinement batches so far, cooldown visits left."""

    visits: int = 0
    batches: int = 0
    cool_left: int = 0


@dataclass
class Session:
    """Everything one mission run keeps between legs."""

    grid: OccupancyGrid
    poses: np.ndarray
    cfg: MiraConfig
    rng: np.random.Generator
    ceiling: int | None
    guides: list[Guide]
    priors: MissionPriors
    roadmap: Roadmap
    h: float
    n0: int
    b_max: int
    samples: list[np.ndarray]
    d2: np.ndarray
    """Squared clearance of the current grid (fields.edt_sq), shared by guides and snapping."""
    added: int = 0
    pairs: dict[tuple, PairState] = field(default_factory=dict)
    refined: list[int] = field(default_factory=list)

    def remaining_budget(self) -> int:
        """Feedback nodes still allowed: global budget and, under a ceiling, resident room."""
        rem = self.b_max - self.added
        if self.ceiling is not None:
            rem = min(rem, self.ceiling - self.roadmap.resident)
        return max(0, rem)

    def k_for(self, cells: np.ndarray) -> np.ndarray:
        """Adaptive k at each cell (k0 everywhere when adaptive connectivity is off)."""
        return connection_k(self.cfg, self.priors, cells, self.roadmap.resident + len(cells))


def connection_k(cfg: MiraConfig, priors: MissionPriors, cells: np.ndarray,
                 n: int) -> np.ndarray:
    """k at each cell: the adaptive bands, raised to PRM*'s k(n) when `connect_star` is on."""
    k = priors.k_for(cells, cfg.k_bands(), cfg.adaptive_k)
    return np.maximum(k, prm_star_k(n)) if cfg.connect_star else k


class MiraPRMPlanner:
    """MIRA-PRM and its ablation variants, one class configured by a `MiraConfig`."""

    def __init__(self, name: str = "mira-prm", config: MiraConfig | None = None,
                 profile: str = "default", repair: str = "local") -> None:
        self.name = name
        self.profile = profile
        self.cfg = config or MiraConfig()
        if repair not in ("local", "rebuild"):
            raise ValueError(f"repair must be 'local' or 'rebuild', not {repair!r}")
        self.repair = repair

    # ----------------------------------------------------------------- build
    def _build(self, grid: OccupancyGrid, poses: np.ndarray, rng: np.random.Generator,
               ceiling: int | None, n0: int, b_max: int, times: TimeBreakdown) -> Session:
        cfg = self.cfg
        t0 = time.perf_counter()
        d2 = edt_sq(grid.free)
        guides = mission_guides(grid, poses, cfg.coarse_factor, d2)
        priors = build_mission_priors(grid, d2, poses, guides, cfg.priors)
        t1 = time.perf_counter()
        reserved = unique_poses(poses)
        taken = np.zeros(grid.shape, dtype=bool)
        taken[reserved[:, 0], reserved[:, 1]] = True
        cells = np.vstack([reserved, priors.draw(n0 - len(reserved), rng, taken)])
        rm = Roadmap(grid, capacity=max(64, n0 + b_max + cfg.repair_nodes + 8))
        rm.add_nodes(cells)
        h = math.sqrt(grid.free_count / max(n0, 1))
        samples = [guide_samples(g, cfg.guide_spacing * h) for g in guides]
        t2 = time.perf_counter()
        rm.connect_all(connection_k(cfg, priors, rm.cells, rm.resident))
        t3 = time.perf_counter()
        times.priors += t1 - t0
        times.sampling += t2 - t1
        times.connection += t3 - t2
        return Session(grid, poses, cfg, rng, ceiling, guides, priors, rm, h, n0, b_max,
                       samples, d2)

    # ------------------------------------------------------------------ legs
    def _diagnose(self, ses: Session, leg: int, q: Query) -> Diagnosis:
        rm = ses.roadmap
        alive = rm.cells[rm.alive]
        guide = ses.guides[leg]
        return diagnose(
            ses.samples[leg], alive, ses.h, success=q.success,
            raw_path=q.cells if q.success else None,
            raw_length=q.length if q.success else math.inf,
            guide_length=guide.length, expansions=q.expansions, n_nodes=len(alive),
            cfg=ses.cfg.diagnose,
        )

    def _refine(self, ses: Session, leg: int, d: Diagnosis, s: int, t: int,
                budget: int) -> tuple[int, tuple[str, ...]]:
        rm = ses.roadmap
        alive_idx = np.flatnonzero(rm.alive)
        pos = np.full(rm.n, -1, dtype=np.int64)
        pos[alive_idx] = np.arange(len(alive_idx))
        # Components matter only for bridge anchors, i.e. after a failed query.
        comp = (rm.components()[alive_idx] if not d.success
                else np.zeros(len(alive_idx), dtype=np.int64))
        place = evidence_aligned_refine(
            ses.grid, d, ses.samples[leg], ses.guides[leg].polyline, rm.cells[alive_idx], comp,
            int(pos[s]), int(pos[t]), ses.h, budget, ses.rng, ses.cfg.refine, ses.d2,
            rm.node_at,
        )
        if len(place.cells) == 0:
            return 0, ()
        before = rm.n
        new = rm.insert_and_connect(place.cells, ses.k_for(place.cells))
        links = place.bridge_links.reshape(-1)  # per new node: (comp(s) link, comp(t) link)
        linked = links >= 0
        if linked.any():
            rm.try_pairs(np.column_stack([np.repeat(new, 2)[linked], alive_idx[links[linked]]]))
        added = rm.n - before
        ses.refined.extend(range(before, rm.n))
        return added, place.kinds

    def _anytime(self, ses: Session, leg: int, s: int, t: int, q: Query, d: Diagnosis,
                 deadline: float, times: TimeBreakdown, counters: Counters,
                 per_round: list[int]) -> tuple[Query, Diagnosis, bool, str]:
        """Profile `anytime`: escalating rounds until the leg is solved or cannot be.

        Returns (query, diagnosis, timed_out, failure reason); `per_round` gets the nodes
        each round added.
        """
        if not ses.guides[leg].feasible:
            return q, d, False, REASON_UNREACHABLE
        level = 0
        while True:
            if past(deadline):
                return q, d, True, REASON_DEADLINE
            b_rem = ses.remaining_budget()
            if b_rem == 0:
                return q, d, False, REASON_CEILING_EXHAUSTED
            tr = time.perf_counter()
            n_new, n_edges = self._escalate(ses, leg, s, t, level, b_rem)
            times.refinement += time.perf_counter() - tr
            ses.added += n_new
            per_round.append(n_new)
            tq = time.perf_counter()
            q = ses.roadmap.query(s, t)
            counters.search_expansions += q.expansions
            times.queries += time.perf_counter() - tq
            counters.refine_rounds += 1
            if q.success:
                tdiag = time.perf_counter()
                d = self._diagnose(ses, leg, q)
                times.refinement += time.perf_counter() - tdiag
                return q, d, False, REASON_NO_PATH
            if n_new == 0 and n_edges == 0:  # every free cell is a node: nothing left to try
                return q, d, False, REASON_UNREACHABLE
            level += 1

    def _escalate(self, ses: Session, leg: int, s: int, t: int, level: int,
                  b_rem: int) -> tuple[int, int]:
        """One anytime round: up to b_batch * 2^level nodes; returns (nodes, edges) added.

        Round 0 first links the endpoint components with PRM*'s k (connections a sparse
        adaptive k missed). Each round places the leg's guide chain (free guide cells, each
        visible from the one before, linked in order; from both ends inward) and fills the
        rest of its batch from the mission prior within a corridor around the guide whose
        width doubles every round (the whole map once the corridor is full).
        """
        rm, cfg, grid = ses.roadmap, ses.cfg, ses.grid
        edges0 = rm.n_edges
        if level == 0:
            comp = rm.components()
            alive = np.flatnonzero(rm.alive)
            ends = alive[(comp[alive] == comp[s]) | (comp[alive] == comp[t])]
            rm.try_pairs(rm.knn_pairs(ends, prm_star_k(rm.resident)))
        b = min(b_rem, cfg.refine.b_batch * 2 ** min(level, 20), grid.free_count - rm.resident)
        chain = guide_chain(grid.free, ses.guides[leg].polyline, cfg.anytime_window)
        at = rm.node_at
        todo = chain[at[chain[:, 0], chain[:, 1]] < 0]
        front = np.arange((len(todo) + 1) // 2)
        order = np.column_stack([front, len(todo) - 1 - front]).reshape(-1)[:len(todo)]
        cells = todo[np.sort(order[:b])]
        rest = b - len(cells)
        if rest > 0:
            taken = at >= 0
            taken[cells[:, 0], cells[:, 1]] = True
            region = np.zeros(grid.shape, dtype=bool)
            mark_near(region, chain, ses.h * 2.0 ** min(level, 20))
            region &= grid.free
            room = int(np.count_nonzero(region & ~taken))
            if room < rest:
                region, room = None, grid.free_count - int(np.count_nonzero(taken))
            cells = np.vstack([cells, ses.priors.draw(min(rest, room), ses.rng, taken, region)])
        if len(cells) == 0:
            return 0, rm.n_edges - edges0
        before = rm.n
        rm.insert_and_connect(cells, ses.k_for(cells))
        ids = rm.node_at[chain[:, 0], chain[:, 1]]
        link = (ids[:-1] >= 0) & (ids[1:] >= 0)
        if link.any():
            rm.try_pairs(np.column_stack([ids[:-1][link], ids[1:][link]]))
        ses.refined.extend(range(before, rm.n))
        return rm.n - before, rm.n_edges - edges0

    def _run_leg(self, ses: Session, leg: int, deadline: float, times: TimeBreakdown,
                 counters: Counters) -> tuple[LegResult, bool]:
        """Algorithm 1 for one leg; returns the leg and whether the deadline passed."""
        cfg = ses.cfg
        rm = ses.roadmap
        a, b = ses.poses[leg], ses.poses[leg + 1]
        s, t = rm.index_of(tuple(a)), rm.index_of(tuple(b))
        t_leg = time.perf_counter()
        if s is None or t is None:
            return failed_leg(REASON_NO_PATH, 0.0, endpoint_missing=True), False
        key = tuple(sorted((tuple(a.tolist()), tuple(b.tolist()))))
        st = ses.pairs.setdefault(key, PairState())
        st.visits += 1
        cool = st.cool_left > 0
        if cool:
            st.cool_left -= 1
        prev: Diagnosis | None = None
        rounds = leg_added = 0
        kinds: list[str] = []
        cooldown_set = timed_out = False
        gate = False
        tau_eff = cfg.tau0
        for r in range(cfg.r_max + 1):
            tq = time.perf_counter()
            q = rm.query(s, t)
            counters.search_expansions += q.expansions
            tdiag = time.perf_counter()
            times.queries += tdiag - tq
            d = self._diagnose(ses, leg, q)
            times.refinement += time.perf_counter() - tdiag
            if past(deadline):
                timed_out = True
                break
            if prev is not None and gains_below(prev, d, cfg.diagnose):
                st.cool_left = cfg.k_cool
                cooldown_set = True
                break
            first = st.visits == 1 and q.success
            tau_eff = cfg.tau0 + (cfg.dtau if first and not d.severe else 0.0)
            gate = (not q.success) or d.severe or d.score >= tau_eff
            b_rem = ses.remaining_budget()
            eligible = (cfg.feedback and gate and r < cfg.r_max and b_rem > 0
                        and st.batches < cfg.b_seg and (not cool or not q.success))
            if not eligible:
                break
            prev = d
            tr = time.perf_counter()
            n_new, new_kinds = self._refine(ses, leg, d, s, t, b_rem)
            times.refinement += time.perf_counter() - tr
            if n_new == 0:
                break
            st.batches += 1
            ses.added += n_new
            leg_added += n_new
            rounds += 1
            kinds.extend(new_kinds)
        reason = REASON_NO_PATH
        per_round: list[int] = []
        if cfg.anytime and not q.success and not timed_out:
            q, d, timed_out, reason = self._anytime(ses, leg, s, t, q, d, deadline, times,
                                                    counters, per_round)
            leg_added += sum(per_round)
        diag = {
            "S": d.support, "Uf": d.unsupported_fraction, "Es": d.support_excess,
            "severe": bool(d.severe), "Dt": d.detour, "Dev": d.deviation, "SL": d.search_load,
            "score": d.score, "tau_eff": tau_eff, "gate": bool(gate), "rounds": rounds,
            "batches": st.batches, "evidence_types": ",".join(sorted(set(kinds))),
            "nodes_added": leg_added, "cooldown_set": cooldown_set, "cool_active": cool,
        }
        if cfg.anytime:
            diag.update(anytime_rounds=len(per_round),
                        anytime_nodes=",".join(str(n) for n in per_round))
        counters.refine_rounds += rounds
        if timed_out:
            return failed_leg(REASON_DEADLINE, time.perf_counter() - t_leg, **diag), True
        if not q.success:
            res = failed_leg(reason, time.perf_counter() - t_leg, **diag)
            res.nodes_added = leg_added
            return res, False
        res = run_leg_query(ses.grid, rm, s, t, times, counters)
        res.time_s = time.perf_counter() - t_leg
        res.nodes_added = leg_added
        res.diagnostics = diag
        return res, False

    # --------------------------------------------------------------- mission
    def plan_mission(self, grid: OccupancyGrid, poses: np.ndarray, rng: np.random.Generator,
                     budget: Budget, deadline: float,
                     updates: Sequence[MapUpdate] = ()) -> MissionResult:
        """Plan the ordered mission; `updates` close cells between legs (Exp.5)."""

        poses = np.asarray(poses, dtype=np.int64).reshape(-1, 2)
        counters, times = Counters(), TimeBreakdown()
        reserved = unique_poses(poses)
        ceiling = budget.node_ceiling
        if ceiling is not None and len(reserved) > ceiling:
            return MissionResult(STATUS_FAILED, REASON_CEILING, [], counters, times)
        n0, b_max = self.cfg.initial_population(len(reserved), ceiling)
        ses = self._build(grid, poses, rng, ceiling, n0, b_max, times)
        counters.nodes_initial = ses.roadmap.n
        legs: list[LegResult] = []
        events: list[dict] = []
        extra_checks = carried_added = 0
        timed_out = False
        pending = sorted(updates, key=lambda u: u.before_leg)
        for j in range(len(poses) - 1):
            if past(deadline):
                timed_out = True
                break
            event = None
            while pending and pending[0].before_leg == j:
                upd = pending.pop(0)
                t_ev = time.perf_counter()
                ses, event = apply_update(self, ses, upd, times)
                extra_checks += event.pop("_old_checks", 0)
                carried_added += event.pop("_old_added", 0)
                event.update(t_start=t_ev, checks_after_repair=ses.roadmap.collision_checks)
            leg, timed_out = self._run_leg(ses, j, deadline, times, counters)
            legs.append(leg)
            if event is not None:
                event["event_time_s"] = time.perf_counter() - event.pop("t_start")
                event["nodes_added"] = event["repair_nodes"] + leg.nodes_added
                event["collision_checks"] = (
                    event["repair_checks"] + ses.roadmap.collision_checks
                    - event.pop("checks_after_repair") + leg.collision_checks)
                event["leg"] = j
                events.append(event)
            if timed_out:
                break
        rm = ses.roadmap
        counters.nodes_added = (ses.added + carried_added
                                + sum(e.get("rebuild_nodes", 0) for e in events))
        counters.nodes_resident_max = max(rm.resident_max,
                                          max((e.get("resident_max_before", 0) for e in events),
                                              default=0))
        counters.edges = rm.n_edges
        counters.collision_checks += rm.collision_checks + extra_checks
        status, reason = mission_status(legs, len(poses) - 1, timed_out)
        diagnostics = {"h": ses.h, "n0": ses.n0, "b_max": ses.b_max,
                       "budget_exhausted": ses.remaining_budget() == 0 and ses.b_max > 0,
                       **{f"prior_weight_{k}": v for k, v in ses.priors.active_weights.items()}}
        return MissionResult(status, reason, legs, counters, times, diagnostics=diagnostics,
                             events=events,
                             artifacts=RoadmapView.of(ses.roadmap, ses.refined, ses.priors.dense_p))
