"""Value checks shared by the parsers of definitions, manifests, sidecars and protocol lines."""

from __future__ import annotations

from numbers import Integral
from typing import Any


def is_int(value: Any) -> bool:
    """True for an integer that is not a bool (YAML and JSON read true/false as bools)."""
    return isinstance(value, Integral) and not isinstance(value, bool)
