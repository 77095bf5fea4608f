"""The record schema (one Arrow schema and its column names), building records from an
evaluation, and reading / writing record part files.

`schema` imports no planner; `build` imports `mira.evaluate`.
"""
