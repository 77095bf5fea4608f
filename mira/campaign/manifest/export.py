"""`export_maps`: a manifest's maps as Moving AI files with closure sidecars, for other tools."""

from __future__ import annotations

from pathlib import Path

from mira.campaign.manifest.layout import Manifest
from mira.errors import InputError
from mira.grid.map_files import closures_path, save_closures, save_grid


def export_maps(manifest: Manifest, out_dir: Path) -> list[Path]:
    """Write every map as Moving AI `<map_id>.map` plus closures sidecars, for other tools."""
    out_dir = Path(out_dir)
    written = []
    for fmap in manifest.maps.values():
        if not fmap.map_id or "/" in fmap.map_id or "\\" in fmap.map_id \
                or fmap.map_id.startswith("."):
            raise InputError(f"map id {fmap.map_id!r} cannot be used as a file name")
        path = out_dir / f"{fmap.map_id}.map"
        save_grid(fmap.grid, path)
        written.append(path)
        if fmap.closures:
            save_closures(fmap.closures, path)
            written.append(closures_path(path))
    return written
