"""Moving AI benchmark files: ``.map`` grids and ``.scen`` scenario lists.

Format (see ``data/movingai/README.md``): a map is ``type octile`` / ``height H`` / ``width W`` /
``map`` followed by H rows of W characters; a scenario file is ``version 1`` (or ``1.0``) and
tab-separated records ``bucket, map, width, height, start x, start y, goal x, goal y, optimal``.
Quirks handled: CRLF line endings, ``version 1.0``, a directory prefix in the map field, and the
multi-agent ``<map>-even-N.scen`` / ``<map>-random-N.scen`` names.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planners.grid import MOVINGAI_BLOCKED, MOVINGAI_FREE


@dataclass(frozen=True)
class Scenario:
    """One scenario record; cells are ``(x, y)``."""

    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal_length: float
    line: int


def _read_lines(path: Path) -> list[str]:
    try:
        text = path.read_text(encoding="ascii", errors="strict")
    except FileNotFoundError:
        raise
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not an ASCII Moving AI file ({exc})") from exc
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


def read_map(path: str | Path) -> np.ndarray:
    """Parse a ``.map`` file into a ``(height, width)`` bool array (``True`` = blocked)."""
    path = Path(path)
    lines = _read_lines(path)
    header: dict[str, str] = {}
    i = 0
    while i < len(lines):
        raw = lines[i].strip()
        i += 1
        if raw == "":
            continue
        if raw.lower() == "map":
            break
        parts = raw.split()
        if len(parts) != 2:
            raise ValueError(f"{path}: line {i}: expected 'key value' header, got {raw!r}")
        header[parts[0].lower()] = parts[1]
    else:
        raise ValueError(f"{path}: no 'map' line ending the header")
    for key in ("height", "width"):
        if key not in header:
            raise ValueError(f"{path}: header has no {key!r} line")
        if not header[key].isdigit() or int(header[key]) <= 0:
            raise ValueError(f"{path}: header {key} {header[key]!r} is not a positive integer")
    height, width = int(header["height"]), int(header["width"])
    if header.get("type", "octile") != "octile":
        raise ValueError(f"{path}: unsupported map type {header['type']!r} (only 'octile')")
    blocked = np.zeros((height, width), dtype=bool)
    for row in range(height):
        lineno = i + row + 1
        if i + row >= len(lines):
            raise ValueError(f"{path}: line {lineno}: expected {height} map rows, file ends after {row}")
        text = lines[i + row]
        if len(text) != width:
            raise ValueError(
                f"{path}: line {lineno}: map row has {len(text)} characters, header says width {width}"
            )
        for col, ch in enumerate(text):
            if ch in MOVINGAI_BLOCKED:
                blocked[row, col] = True
            elif ch not in MOVINGAI_FREE:
                raise ValueError(f"{path}: line {lineno}, column {col + 1}: unknown map character {ch!r}")
    for extra in lines[i + height :]:
        if extra.strip():
            raise ValueError(f"{path}: more map rows than the header's height {height}")
    return blocked


def load_scenarios(path: str | Path) -> list[Scenario]:
    """Parse a ``.scen`` file into :class:`Scenario` records (file order)."""
    path = Path(path)
    lines = _read_lines(path)
    out: list[Scenario] = []
    start = 0
    if lines and lines[0].strip().lower().startswith("version"):
        ver = lines[0].split()
        if len(ver) != 2 or ver[1] not in ("1", "1.0"):
            raise ValueError(f"{path}: line 1: unsupported scenario version {lines[0]!r}")
        start = 1
    for idx in range(start, len(lines)):
        raw = lines[idx].strip()
        if not raw:
            continue
        lineno = idx + 1
        fields = raw.split("\t") if "\t" in raw else raw.split()
        if len(fields) != 9:
            raise ValueError(f"{path}: line {lineno}: expected 9 fields, got {len(fields)}")
        try:
            bucket, w, h, sx, sy, gx, gy = (int(fields[k]) for k in (0, 2, 3, 4, 5, 6, 7))
            optimal = float(fields[8])
        except ValueError as exc:
            raise ValueError(f"{path}: line {lineno}: malformed number ({exc})") from exc
        for name, (x, y) in (("start", (sx, sy)), ("goal", (gx, gy))):
            if not (0 <= x < w and 0 <= y < h):
                raise ValueError(f"{path}: line {lineno}: {name} ({x}, {y}) outside {w}x{h}")
        out.append(Scenario(bucket, Path(fields[1]).name, w, h, (sx, sy), (gx, gy), optimal, lineno))
    return out


_MAPF_SCEN = re.compile(r"^(?P<map>.+)-(even|random)-\d+\.scen$")


def map_for_scenario(scen_path: str | Path) -> Path:
    """The ``.map`` file a scenario file belongs to, beside it (``x.map.scen`` → ``x.map``;
    ``x-even-3.scen`` → ``x.map``)."""
    scen_path = Path(scen_path)
    name = scen_path.name
    if name.endswith(".map.scen"):
        return scen_path.with_name(name[: -len(".scen")])
    m = _MAPF_SCEN.match(name)
    if m:
        return scen_path.with_name(m.group("map") + ".map")
    raise ValueError(f"{scen_path}: cannot tell which map this scenario file is for")
