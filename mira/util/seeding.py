"""Run keys and per-run RNGs derived only from the run's identifying fields.

The same fields give the same key and the same random stream on any worker, in any order,
at any worker count.
"""

from __future__ import annotations

import hashlib

import numpy as np

_SEP = "\x1f"


def _digest(fields: tuple[object, ...]) -> bytes:
    return hashlib.sha256(_SEP.join(str(f) for f in fields).encode("utf-8")).digest()


def stable_key(*fields: object) -> str:
    """A 16-hex-digit stable hash of the fields (a run key when given the run-key fields)."""
    return _digest(fields).hex()[:16]


def seed_sequence(*fields: object) -> np.random.SeedSequence:
    """A SeedSequence built from a SHA-256 of the fields (not Python's salted `hash`)."""
    words = np.frombuffer(_digest(fields), dtype="<u4")
    return np.random.SeedSequence([int(w) for w in words])


def rng_for(*fields: object) -> np.random.Generator:
    """The per-run random generator for these fields."""
    return np.random.default_rng(seed_sequence(*fields))


def run_rng(run_key: str, seed: int) -> np.random.Generator:
    """The random generator of one run: its key and seed (campaign runs and `mira plan`)."""
    return rng_for(run_key, seed)
