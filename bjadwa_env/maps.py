"""Maps for the scenarios: built-in maps by name (``planners.maps``) or Moving AI ``.map`` files."""

from __future__ import annotations

from pathlib import Path

from planners.grid import GridMap
from planners.maps import BUILTIN_MAPS, builtin_endpoints, builtin_map

Endpoints = tuple[tuple[int, int], tuple[int, int]]


def load_map(name_or_path: str, resolution: float) -> tuple[GridMap, Endpoints | None]:
    """``(grid, (start, goal) or None)`` for a built-in map name or a Moving AI ``.map`` path.

    Raises ``ValueError`` naming the map if it is neither.
    """
    path = Path(name_or_path)
    if path.suffix == ".map":
        if not path.is_file():
            raise ValueError(f"config key 'map': no such Moving AI map file {str(path)!r}")
        return GridMap.from_movingai(path, resolution=resolution), None
    if name_or_path not in BUILTIN_MAPS:
        raise ValueError(f"config key 'map': unknown map {name_or_path!r}; use a .map path or one of "
                         f"{sorted(BUILTIN_MAPS)}")
    return builtin_map(name_or_path, resolution=resolution), builtin_endpoints(name_or_path)
