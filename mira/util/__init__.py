"""Small helpers every layer may use: atomic writes, run-key seeding, provenance, value checks.

Imports nothing from mira but `mira.errors`.
"""
