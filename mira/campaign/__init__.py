"""The campaign vocabulary and its files: `spec` (Protocol, MapSpec, MissionSpec, RunSpec,
Design, the protocol defaults and PAR-2), `definition` (experiments/*.yaml -> Design) and
`manifest` (freeze, load, check, export a frozen manifest).

Imports `mira.grid`, `mira.util` and `mira.errors`; `definition` checks algorithm names and
overrides against `mira.planners.registry`.
"""
