"""Small helpers every layer may use: atomic writes, run-key seeding, provenance.

Imports nothing from mira but `mira.errors`.
"""
