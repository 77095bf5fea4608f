"""The scale benchmark (benchmarks/scale.py) with its default arguments, for `make bench`:
the five public Moving AI maps enlarged up to 4096 per side, plus the ROS maps."""

from __future__ import annotations

from scale import main

if __name__ == "__main__":
    main([])
