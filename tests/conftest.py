"""Test settings: hypothesis without deadlines (numba compiles on first call); fixed in CI.

The tests mirror the package folders (tests/planners/ for mira/planners/, ...); the shared
helpers (_cli, _paths, _brute, _alloc_planner) sit here, on the path of every test.
"""

import os
import sys
from pathlib import Path

from hypothesis import settings

sys.path.insert(0, str(Path(__file__).resolve().parent))

settings.register_profile("dev", deadline=None)
settings.register_profile("ci", deadline=None, derandomize=True, print_blob=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
