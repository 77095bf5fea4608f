"""MIRA-PRM's parameters and the named variants of the paper's ablations (one class, many configs).

Defaults are the paper's principal profile where it gives them ([P]) and the spec's design
choices elsewhere ([DC]; README "Design choices", docs/fidelity.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import ClassVar

from mira.planners.graph.roadmap import NEIGHBOUR_RULES
from mira.planners.mira_prm.diagnose import DiagnoseConfig
from mira.planners.mira_prm.priors import PriorConfig
from mira.planners.mira_prm.refine import RefineConfig
from mira.planners.parameters import Choices


@dataclass(frozen=True)
class MiraConfig:
    """Every knob of MIRA-PRM and its variants."""

    RANGES: ClassVar[dict] = {"k0": (1, 4096), "neighbours": Choices(NEIGHBOUR_RULES),
        "n0_fraction": (1, 1000), "n0_dev": (1, 2**31 - 1), "r_max": (0, 1000),
        "b_seg": (0, 1000), "tau0": (0.0, 1.0), "dtau": (0.0, 1.0), "k_cool": (0, 1000),
        "coarse_factor": (1, 4096), "guide_ratio": (0.01, 1e6), "guide_spacing": (0.01, 100.0),
        "anytime_window": (1, 2**31 - 1)}
    """Declared ranges (mira.planners.parameters; unlisted fields: their type's range)."""

    priors: PriorConfig = field(default_factory=PriorConfig)
    adaptive_k: bool = True
    """Adaptive connectivity (on exactly when the geometry prior is on, in the variants)."""
    feedback: bool = True
    """Evidence-gated refinement; without it the roadmap never grows after the build."""
    k0: int = 5
    neighbours: str = "candidates"
    """How "k nearest" is read (graph.roadmap.NEIGHBOUR_RULES): the k(x) nearest are the candidate
    pairs (the default), or "accepted": the nearest nodes until k(x) edges are free."""
    n0_fraction: tuple[int, int] = (2, 5)
    """Matched-resident rule under a ceiling: N0 = max(|U|, ceil(N_max * 2/5)), in integers."""
    n0_dev: int = 420
    """Initial roadmap size without a ceiling (development campaigns) [DC]."""
    b_max_dev: int = 80
    """Global feedback budget without a ceiling [DC]."""
    r_max: int = 3
    b_seg: int = 4
    tau0: float = 0.35
    dtau: float = 0.15
    k_cool: int = 2
    coarse_factor: int = 2
    """Block size of the guides' coarse grid when `multires` is off (the paper's reading)."""
    multires: bool = False
    """Guides from the map's coarse pyramid: each leg on the coarsest level that connects it
    (block size at most h / guide_ratio), unreachable legs told by the map's components."""
    guide_ratio: float = 8.0
    region_guides: bool = False
    """With `multires`: each leg's guide is the chain of the map's region graph (blocks of
    about side / 64, exact connectivity), searched instead of the pyramid [DC]."""
    guide_spacing: float = 0.5
    """Guide samples every guide_spacing * h cells."""
    repair_radius: float = 1.5
    """Local repair: nodes and cells within repair_radius * h of the change are affected."""
    repair_nodes: int = 12
    diagnose: DiagnoseConfig = field(default_factory=DiagnoseConfig)
    refine: RefineConfig = field(default_factory=RefineConfig)
    anytime: bool = False
    """Profile `anytime`: a leg still unsolved after the paper's rounds keeps refining, with
    escalating rounds, until it is solved, the node budget is spent or the deadline passes."""
    anytime_budget: int = 4000
    """Feedback nodes an `anytime` run may add without a ceiling (a ceiling binds otherwise)."""
    anytime_window: int = 8
    """Guide cells out of sight before the guide chain places its next vertex."""
    connect_star: bool = False
    """Connect with k >= PRM*'s k(n) = ceil(e (1 + 1/2) ln n) (profile `anytime`)."""

    def k_bands(self) -> tuple[int, int, int]:
        """(k in strong geometry band g > 0.80, k in 0.55 < g <= 0.80, k0 elsewhere)."""
        return (math.floor(1.6 * self.k0), math.floor(1.3 * self.k0), self.k0)

    def initial_population(self, n_unique: int, ceiling: int | None) -> tuple[int, int]:
        """(N0, B_max) for a mission with n_unique reserved poses under `ceiling`."""
        if ceiling is None:
            extra = self.anytime_budget if self.anytime else self.b_max_dev
            return max(n_unique, self.n0_dev), (extra if self.feedback else 0)
        if not self.feedback:
            return ceiling, 0
        num, den = self.n0_fraction
        n0 = max(n_unique, -(-ceiling * num // den))
        return n0, max(0, ceiling - n0)


def _priors(geometry: bool, mission_flow: bool, inspection: bool) -> PriorConfig:
    return PriorConfig(geometry=geometry, mission_flow=mission_flow, inspection=inspection)


def variant(geometry: bool, mission_flow: bool, inspection: bool, feedback: bool,
            **overrides) -> MiraConfig:
    """A MIRA-PRM variant: which priors are on, and feedback; adaptive k follows geometry."""
    cfg = MiraConfig(priors=_priors(geometry, mission_flow, inspection), adaptive_k=geometry,
                     feedback=feedback)
    return replace(cfg, **overrides) if overrides else cfg


@dataclass(frozen=True)
class VariantSpec:
    """A registered MIRA-PRM configuration."""

    name: str
    description: str
    config: MiraConfig


VARIANTS: tuple[VariantSpec, ...] = (
    VariantSpec("mira-prm", "MIRA-PRM: mission priors, adaptive k, evidence-gated refinement.",
                variant(True, True, True, True)),
    VariantSpec("uniform-prm", "MIRA class, uniform sampling, k0 = 5, no feedback (ablation).",
                variant(False, False, False, False)),
    VariantSpec("structure-prm", "MIRA class, geometry prior + adaptive k, no feedback.",
                variant(True, False, False, False)),
    VariantSpec("cum-structure-inspection",
                "MIRA class, geometry + inspection priors, adaptive k, no feedback.",
                variant(True, False, True, False)),
    VariantSpec("mission-static",
                "MIRA class, all three priors, adaptive k, no feedback (= LOO-feedback).",
                variant(True, True, True, False)),
    VariantSpec("mission-only", "Alias of mission-static (the paper's Exp.2 name).",
                variant(True, True, True, False)),
    VariantSpec("loo-feedback", "Alias of mission-static (full minus feedback).",
                variant(True, True, True, False)),
    VariantSpec("feedback-only", "MIRA class, uniform sampling, k0 = 5, with feedback.",
                variant(False, False, False, True)),
    VariantSpec("loo-structure", "Full minus geometry prior and adaptive k.",
                variant(False, True, True, True)),
    VariantSpec("loo-mission-flow", "Full minus the mission-flow prior.",
                variant(True, False, True, True)),
    VariantSpec("loo-inspection", "Full minus the inspection prior.",
                variant(True, True, False, True)),
)
