"""MIRA."""
