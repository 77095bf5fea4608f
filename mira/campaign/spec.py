"""The vocabulary shared by experiment definitions, frozen manifests and the runner.

An experiment definition (`experiments/*.yaml`) expands into a `Design`: the maps to build,
the missions to draw on them and one `RunSpec` per run key. Freezing turns the design into a
manifest (maps and missions materialised, every file hashed); the runner executes RunSpecs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

from mira.util.protocol import DEADLINE_S, PAR_FACTOR, RESAMPLES
from mira.util.seeding import run_rng, stable_key


@dataclass(frozen=True)
class Limits:
    """The size budget of a definition or a command. Past it, one error line names the field
    and the limit; a definition may raise a limit explicitly under `limits:`, a command with
    `--allow-large`. The defaults hold 20x the paper's largest campaign (Exp.1: 50,400 keys)."""

    run_keys: int = 1_000_000
    """Run keys (and drawn missions) of one definition."""
    map_cells: int = 4096 * 4096
    """Cells of one generated map (height x width); also bounds a node ceiling."""
    seeds: int = 10_000
    """Planner seeds of one definition or condition."""
    targets: int = 1_000
    """Inspection targets of one mission."""


LIMITS = Limits()
"""The default size budget."""

SEQUENCE_MISSION = "mission"
"""Plan the mission's legs q0 -> q1 -> ... -> qm once."""
SEQUENCE_PATROL = "patrol"
"""Exp.2: a closed patrol over the mission's poses, repeated `epochs` times on one roadmap."""


@dataclass(frozen=True)
class Protocol:
    """Protocol constants of a campaign (the manifest carries them; nothing else hard-codes)."""

    deadline_s: float = DEADLINE_S
    par_factor: float = PAR_FACTOR
    seeds_per_unit: int | None = None
    """Seeds the protocol prescribed per unit, when it differs from the seeds run (Exp.9: 5)."""
    resamples: int = RESAMPLES


@dataclass(frozen=True)
class MapSpec:
    """A map to build: a procedural family with seed, size and parameters, or a map file."""

    map_id: str
    family: str
    seed: int = 0
    height: int = 96
    width: int = 128
    params: dict = field(default_factory=dict)
    path: str | None = None
    """A map file (relative to the experiment file) instead of a generator."""


@dataclass(frozen=True)
class MissionSpec:
    """A mission to draw on a map (poses are materialised when the manifest is frozen)."""

    mission_id: str
    map_id: str
    pattern: str
    n_targets: int
    seed: int
    clearance: float = 1.5
    min_separation: float = 6.0
    poses: tuple[tuple[int, int], ...] | None = None
    """A scenario mission's given poses (start, goal), (row, col); None: drawn at freezing."""
    bucket: int | None = None
    """A scenario line's bucket (Moving AI: floor(optimum / 4))."""
    optimum: float | None = None
    """A scenario line's published optimal length (8-connected, no corner cutting)."""
    source: str | None = None
    """A scenario mission's origin, `<scen path relative to the definition>:<line>`."""


SCENARIO_PATTERN = "scenario"
"""The `pattern` of a mission taken from a scenario file (one target: start, then goal)."""


RUN_IDENTITY = ("experiment", "condition", "map_id", "mission_id", "algorithm", "profile", "seed")
"""The RunSpec fields that name a run: a record carries them, and they must match its key's."""


@dataclass(frozen=True)
class RunSpec:
    """One run key: which planner configuration runs on which mission, with which seed."""

    experiment: str
    condition: str
    map_id: str
    mission_id: str
    algorithm: str
    profile: str
    seed: int
    node_ceiling: int | None = None
    overrides: str = "{}"
    """Planner parameter overrides as canonical JSON (e.g. {"n0_dev": 70})."""
    sequence: str = SEQUENCE_MISSION
    epochs: int = 1
    closure: str | None = None
    """Exp.5: the closure event of the map applied before leg `closure_before_leg` (0-based)."""
    closure_before_leg: int | None = None
    plugin: str = ""
    """A plug-in planner's identity (`PluginRef.token`: kind, target, version) as canonical
    JSON; empty for a built-in planner."""

    @property
    def run_key(self) -> str:
        """Stable hash of the identifying fields (profile included: Exp.5's methods differ
        only by profile; overrides included: Exp.8's levels differ only by them; a plug-in's
        identity, version included, only when there is one, so built-in keys never change)."""
        fields = (self.experiment, self.condition, self.map_id, self.mission_id,
                  self.algorithm, self.profile, self.overrides, self.seed)
        return stable_key(*fields, self.plugin) if self.plugin else stable_key(*fields)

    def rng(self):
        """The run's own random generator, from the run key fields only."""
        return run_rng(self.run_key, self.seed)

    def overrides_dict(self) -> dict:
        """Overrides as a dict."""
        return json.loads(self.overrides)


def canonical_overrides(overrides: dict | None) -> str:
    """Overrides as canonical JSON (sorted keys), so equal overrides give equal run keys."""
    return json.dumps(overrides or {}, sort_keys=True, separators=(",", ":"))


@dataclass(frozen=True)
class Design:
    """The expanded experiment: maps, missions and run keys, in a stable order."""

    experiment: str
    protocol: Protocol
    maps: tuple[MapSpec, ...]
    missions: tuple[MissionSpec, ...]
    runs: tuple[RunSpec, ...]
    expected_records: int
    """Planner-run records the paper counts (Exp.2: 48 per run key; Exp.5: 8 per key)."""
