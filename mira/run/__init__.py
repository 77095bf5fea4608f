"""Running a frozen campaign: one run key, tasks, the part store and its lock, progress,
the loky / Dask backends, the campaign loop with resume, and the results check.

Imports every layer below it; nothing imports it but `mira.pipeline` and the CLI.
"""
