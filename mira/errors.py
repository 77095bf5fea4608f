"""Error types that the CLI maps to exit codes (bad input = 2)."""

from __future__ import annotations


class InputError(Exception):
    """Bad user input: a file, field or argument that cannot be used; exit code 2.

    The message names the file, field or argument so the user can fix it.
    """


class MissionError(InputError):
    """A mission cannot be drawn or used on the given map."""
