"""The collision model and grid search the planners share: the exact supercover walk and
batched segment checks (`collision`), the binary heap, grid A*, and the common greedy shortcut.

Imports only `mira.grid`.
"""
