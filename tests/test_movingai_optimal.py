"""Exact planners reproduce the Moving AI optimal lengths (8-connected, no corner cutting).

Samples every scenario file of ``data/movingai``: its longest few scenarios plus a seeded random
draw; ``benchmarks/planning.py`` runs all of them and reports the maximum error.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planners import GridMap, load_scenarios, map_for_scenario, plan, validate_path

MOVINGAI = Path(__file__).resolve().parents[1] / "data" / "movingai"
SCEN_FILES = sorted(MOVINGAI.glob("*/*.scen"))
PER_MAP = 20
LONGEST = 5


def sample_scenarios(scen_path: Path, count: int = PER_MAP, longest: int = LONGEST, seed: int = 0):
    """The ``longest`` longest scenarios of a file plus a seeded draw up to ``count`` in total."""
    scen = load_scenarios(scen_path)
    order = sorted(range(len(scen)), key=lambda i: -scen[i].optimal_length)
    chosen = order[:longest]
    rest = np.random.default_rng(seed).permutation(order[longest:])[: max(count - longest, 0)]
    return [scen[i] for i in list(chosen) + sorted(rest.tolist())]


@pytest.fixture(scope="module", params=SCEN_FILES, ids=lambda p: p.stem)
def suite(request):
    scen_path = request.param
    grid = GridMap.from_movingai(map_for_scenario(scen_path))
    return grid, sample_scenarios(scen_path)


def test_every_family_is_present():
    assert len(SCEN_FILES) == 10
    assert {p.parent.name for p in SCEN_FILES} == {"dao", "mapf", "maze", "random", "room", "street"}


@pytest.mark.parametrize("method", ["astar", "bidirectional_astar", "dijkstra"])
def test_exact_methods_match_movingai_optimum(suite, method):
    grid, scenarios = suite
    for sc in scenarios:
        r = plan(grid, sc.start, sc.goal, method=method)
        assert r.success, f"{method} found no path on line {sc.line}"
        ok, why = validate_path(grid.blocked, r.path, sc.start, sc.goal)
        assert ok, f"{method} line {sc.line}: {why}"
        assert r.length == pytest.approx(sc.optimal_length, abs=1e-3), f"line {sc.line}"


def test_manhattan_astar_is_valid_and_never_shorter(suite):
    """The paper's A* setting (Eq. 2) is inadmissible on 8-connected grids: valid paths, never
    shorter than the optimum."""
    grid, scenarios = suite
    for sc in scenarios:
        r = plan(grid, sc.start, sc.goal, method="astar", heuristic="manhattan")
        assert r.success and validate_path(grid.blocked, r.path, sc.start, sc.goal)[0]
        assert r.length >= sc.optimal_length - 1e-6


@pytest.mark.parametrize("stem", ["Boston_0_256.map", "random512-40-5.map"])
def test_manhattan_trades_length_for_expansions(stem):
    """Where obstacles are many, the paper's Manhattan A* expands fewer nodes than octile A*
    on most scenarios and returns a longer path on some."""
    scen_path = next(p for p in SCEN_FILES if p.stem == stem)
    grid = GridMap.from_movingai(map_for_scenario(scen_path))
    fewer = longer = 0
    scenarios = sample_scenarios(scen_path)
    for sc in scenarios:
        man = plan(grid, sc.start, sc.goal, method="astar", heuristic="manhattan")
        octile = plan(grid, sc.start, sc.goal, method="astar")
        fewer += man.expanded < octile.expanded
        longer += man.length > octile.length + 1e-6
    assert fewer > len(scenarios) // 2
    assert longer > 0
