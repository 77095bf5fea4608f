"""The independent validator (`validator`) and the paths file format (`paths_file`).

Shares no code with the planners: imports only `mira.grid`, `mira.errors` and `mira.util`.
"""
