"""Planners: one module per family, a shared contract, a registry."""
