"""Roadmap and tree data structures with their compiled kernels: the persistent kNN roadmap
with graph A*, the RRT-family trees, and the structure-node extraction of LE-HG-PRM.

Imports `mira.grid` and `mira.planners.geometry`.
"""
