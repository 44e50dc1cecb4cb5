"""Built-in grid maps of the paper's kind, stored as ASCII text in ``planners/maps/*.txt``.

The paper (Xin et al., Sensors 2025) does not publish its maps, so these are our own, built like
its figures: rectangular obstacle blocks on an open grid, the start near the bottom-left corner
and the goal near the top-right one. In each file ``#`` is a blocked cell, ``.`` a free one and
``S`` / ``G`` mark the default start and goal (both free cells). Sizes follow the paper: Maps 4
and 5 are 20×20 and 30×30 (Table 5, Figs. 13–15); Maps 1 and 2 stand in for the larger maps of
Tables 1–3.

>>> grid = builtin_map("map5")
>>> start, goal = builtin_endpoints("map5")
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from planners.grid import GridMap

#: Directory holding the ``<name>.txt`` map files (shipped as package data).
MAPS_DIR = Path(__file__).with_name("maps")

#: Built-in map names → a one-line description.
BUILTIN_MAPS: dict[str, str] = {
    "map1": "50x50, dense blocks (40% blocked); stands in for the paper's Map 1 (Table 1)",
    "map2": "40x40, medium blocks (29% blocked); stands in for the paper's Map 2 (Tables 1-3, Fig. 10)",
    "map4": "20x20, 11 blocks; of the kind of the paper's Map 4 (Table 5, Figs. 13 and 15)",
    "map5": "30x30, 16 blocks; of the kind of the paper's Map 5 (Table 5, Fig. 14)",
}


def _check_name(name: str) -> str:
    if name not in BUILTIN_MAPS:
        raise ValueError(f"unknown built-in map {name!r}; choose one of {sorted(BUILTIN_MAPS)}")
    return name


@cache
def builtin_text(name: str) -> str:
    """The ASCII text of built-in map ``name`` (with its ``S`` and ``G`` marks)."""
    return (MAPS_DIR / f"{_check_name(name)}.txt").read_text(encoding="utf-8")


def builtin_map(name: str, resolution: float = 1.0) -> GridMap:
    """Built-in map ``name`` as a :class:`GridMap` with ``resolution`` metres per cell.

    Raises ``ValueError`` naming the available maps if ``name`` is unknown.
    """
    return GridMap.from_ascii(builtin_text(name), resolution=resolution, name=name)


def builtin_endpoints(name: str) -> tuple[tuple[int, int], tuple[int, int]]:
    """Default ``(start, goal)`` cells ``(x, y)`` of built-in map ``name`` (its ``S`` and ``G``)."""
    found = ascii_endpoints(builtin_text(name), str(MAPS_DIR / f"{name}.txt"))
    if found is None:
        raise ValueError(f"{MAPS_DIR / (name + '.txt')}: no 'S' and 'G' marks")
    return found


def ascii_endpoints(text: str, source: str = "ascii map") -> tuple[tuple[int, int], tuple[int, int]] | None:
    """The cells ``(x, y)`` of the ``S`` and ``G`` marks of an ASCII map, ``None`` if it has neither.

    Rows are counted as :meth:`GridMap.from_ascii` counts them (blank lines skipped). Raises
    ``ValueError`` if only one is present or either appears more than once.
    """
    marks: dict[str, list[tuple[int, int]]] = {"S": [], "G": []}
    rows = [ln for ln in text.strip("\n").split("\n") if ln.strip()]
    for y, row in enumerate(rows):
        for x, ch in enumerate(row):
            if ch in marks:
                marks[ch].append((x, y))
    if not marks["S"] and not marks["G"]:
        return None
    for ch, cells in marks.items():
        if len(cells) != 1:
            raise ValueError(f"{source}: expected exactly one {ch!r} mark, found {len(cells)}")
    return marks["S"][0], marks["G"][0]
