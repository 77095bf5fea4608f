#!/usr/bin/env python3
"""A MIRA planner program (docs/planner-protocol.md): each leg is the straight segment between
its poses when every cell it touches is free, else the leg fails. Standard library only."""
import ast
import json
import sys
import time


def load_free(path):
    """The grid of a boolean .npy file (True = free) as rows of bytes (nonzero = free)."""
    with open(path, "rb") as fh:
        major = fh.read(8)[6]  # b"\x93NUMPY", major, minor
        size = int.from_bytes(fh.read(2 if major == 1 else 4), "little")
        header = ast.literal_eval(fh.read(size).decode("latin1"))
        height, width = header["shape"]
        data = fh.read()
    return [data[r * width:(r + 1) * width] for r in range(height)]


def segment_free(free, a, b):
    """True when every cell whose closed square meets segment a-b is free (exact integers)."""
    (r0, c0), (r1, c1) = a, b
    for r in range(min(r0, r1), max(r0, r1) + 1):
        for c in range(min(c0, c1), max(c0, c1) + 1):
            # side of the segment's line for each corner (r +- 1/2, c +- 1/2), doubled
            sides = [(c1 - c0) * (2 * (r - r0) + i) - (r1 - r0) * (2 * (c - c0) + j)
                     for i in (-1, 1) for j in (-1, 1)]
            touched = not (all(s > 0 for s in sides) or all(s < 0 for s in sides))
            if touched and not free[r][c]:
                return False
    return True


def main():
    maps = {}
    for line in sys.stdin:  # one request per line; EOF ends the program
        t0 = time.perf_counter()
        req = json.loads(line)
        path = req["map"]["path"]
        if path not in maps:
            maps[path] = load_free(path)
        poses = req["poses"]
        legs = [[a, b] if segment_free(maps[path], a, b) else []
                for a, b in zip(poses[:-1], poses[1:], strict=True)]
        reply = {"legs": legs, "status": "ok" if all(legs) else "failed",
                 "counters": {"collision_checks": len(legs)}}
        if not all(legs):
            reply["failure_reason"] = "no_straight_path"
        reply["diagnostics"] = {"planner_time_s": time.perf_counter() - t0}
        sys.stdout.write(json.dumps(reply) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
