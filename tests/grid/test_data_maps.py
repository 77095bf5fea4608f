"""The public maps shipped in data/maps/: checksums, completeness of the checksum lists, and the
ROS map_server maps loading with the size and resolution their files state. No network."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import pytest
from _paths import DATA, ROS_DIR

from mira.grid.map_files import load_grid

MAPS_DIR = DATA / "maps"
NOT_LISTED = ("README.md", "SHA256SUMS")
"""Files a folder with a SHA256SUMS need not list (besides LICENSE*)."""
_SUM_LINE = re.compile(r"([0-9a-f]{64}) [ *](.+)")

# Facts from the files themselves (image header and YAML `resolution`), as (rows, columns).
ROS_MAPS = {
    "nav2_warehouse/warehouse.yaml": ((1674, 1006), 0.03),
    "nav2_depot/depot.yaml": ((307, 604), 0.05),
    "aws_small_warehouse/map.yaml": ((1504, 1536), 0.02),
    "stata_basement/stata_basement.yaml": ((1300, 1730), 0.0504),
}


def _sum_files() -> list[Path]:
    return sorted(MAPS_DIR.rglob("SHA256SUMS"))


def _parse_sums(path: Path) -> dict[str, str]:
    """`sha256sum` output: '<64 hex> <space or *><relative path>' per line."""
    sums: dict[str, str] = {}
    for lineno, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        m = _SUM_LINE.fullmatch(line)
        assert m, f"{path}:{lineno}: not a sha256sum line: {line!r}"
        digest, rel = m.groups()
        assert rel not in sums, f"{path}:{lineno}: {rel} listed twice"
        sums[rel] = digest
    return sums


def _sha256(path: Path) -> str:
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def _data_files(folder: Path) -> set[str]:
    """Every file under `folder` a checksum list must cover, as a POSIX path relative to it."""
    return {
        p.relative_to(folder).as_posix()
        for p in folder.rglob("*")
        if p.is_file() and p.name not in NOT_LISTED and not p.name.startswith("LICENSE")
    }


def test_expected_checksum_lists_exist():
    folders = {p.parent for p in _sum_files()}
    assert MAPS_DIR / "movingai" in folders
    assert ROS_DIR in folders


@pytest.mark.parametrize("sums", _sum_files(), ids=lambda p: p.parent.name)
def test_checksums_match_and_cover_every_data_file(sums: Path):
    folder = sums.parent
    listed = _parse_sums(sums)
    assert listed, f"{sums} is empty"
    missing = sorted(rel for rel in listed if not (folder / rel).is_file())
    assert not missing, f"{sums} lists files that do not exist: {missing}"
    wrong = sorted(rel for rel, digest in listed.items() if _sha256(folder / rel) != digest)
    assert not wrong, f"{sums}: checksum mismatch for {wrong}"
    unlisted = sorted(_data_files(folder) - set(listed))
    assert not unlisted, f"{sums} does not list {unlisted}"


def test_every_ros_map_is_recorded():
    on_disk = {p.relative_to(ROS_DIR).as_posix() for p in ROS_DIR.rglob("*.yaml")}
    assert on_disk == set(ROS_MAPS)


@pytest.mark.parametrize("rel", sorted(ROS_MAPS))
def test_ros_map_loads(rel: str):
    shape, resolution = ROS_MAPS[rel]
    grid = load_grid(ROS_DIR / rel)
    assert grid.shape == shape
    assert grid.resolution == pytest.approx(resolution)
    assert grid.meta["format"] == "ros"
    assert 0.0 < grid.free_fraction < 1.0
