"""Unit tests of the global-search core: heaps, move tables, A*, Dijkstra, BA*, Floyd-A*, Theta*."""

from __future__ import annotations

import numpy as np
import pytest

from planners import GridMap, plan, segment_is_free, validate_path
from planners.search._heap import heap4_new, heap4_pop, heap4_push, pop, sift_up
from planners.search.astar import move_is_free
from planners.search.neighbourhoods import MOVES_8, MOVES_24
from planners.search.workspace import PAD, workspace


def random_grid(rng: np.random.Generator, h: int, w: int, density: float) -> GridMap:
    return GridMap.from_array(rng.random((h, w)) < density)


def random_pairs(seed: int, h: int, w: int, density: float, count: int) -> tuple[GridMap, list]:
    """A random grid and ``count`` random pairs of its free cells (``(x, y)`` tuples)."""
    rng = np.random.default_rng(seed)
    grid = random_grid(rng, h, w, density)
    free = np.argwhere(~grid.blocked)[:, ::-1]
    return grid, [(tuple(free[i]), tuple(free[j])) for i, j in rng.integers(0, len(free), (count, 2))]


def solved_together(grid: GridMap, pairs: list, *variants: dict):
    """Each variant (``plan`` keyword arguments) on each pair: they all succeed or all fail;
    yields ``(s, g, results)`` for the pairs they solve."""
    for s, g in pairs:
        results = [plan(grid, s, g, **v) for v in variants]
        assert len({r.success for r in results}) == 1, (s, g)
        if results[0].success:
            yield s, g, results


# ------------------------------------------------------------------------------------ heaps
def test_heap4_pops_in_key_order():
    rng = np.random.default_rng(3)
    keys, nodes = heap4_new(2000)
    size = 0
    reference: list[tuple[float, int]] = []
    out: list[float] = []
    for step in range(1500):
        if rng.random() < 0.6 or size == 0:
            k = float(rng.integers(0, 50)) + rng.random() * (rng.random() < 0.5)
            size = heap4_push(keys, nodes, size, k, step)
            reference.append((k, step))
        else:
            top = keys[0]
            node, size = heap4_pop(keys, nodes, size)
            assert top == min(r[0] for r in reference)
            assert (top, node) in reference
            reference.remove((top, node))
            out.append(top)
    while size:
        out.append(keys[0])
        _, size = heap4_pop(keys, nodes, size)
    assert size == 0


def test_indexed_heap4_tracks_slots_and_decreases_keys():
    """BJA*'s open lists: ``pos`` holds every open node's slot, a decrease-key is ``sift_up`` from
    it, and pops come in key order."""
    rng = np.random.default_rng(4)
    keys, nodes = heap4_new(64)
    pos = np.full(64, -1, np.int32)
    best: dict[int, float] = {}
    size = 0
    for node in range(40):
        best[node] = float(rng.integers(0, 1000))
        sift_up(keys, nodes, pos, 0, size, best[node], node)
        size += 1
    for node in rng.permutation(40)[:15].tolist():
        best[node] -= float(rng.integers(1, 500))
        sift_up(keys, nodes, pos, 0, int(pos[node]), best[node], node)
    for i in range(size):
        assert pos[nodes[i]] == i
    order = []
    while size:
        order.append(keys[0])
        node, size = pop(keys, nodes, pos, 0, size)
        assert best.pop(node) == order[-1]
        assert all(pos[nodes[i]] == i for i in range(size))
    assert order == sorted(order) and not best


# ------------------------------------------------------------------------------ move tables
@pytest.mark.parametrize("moves", [MOVES_8, MOVES_24], ids=["8", "24"])
def test_move_table_equals_segment_rule(moves):
    """The precomputed touched-cell offsets reproduce ``segment_is_free`` for every move."""
    rng = np.random.default_rng(7)
    grid = random_grid(rng, 13, 17, 0.3)
    ws = workspace(grid)
    mt = ws.moves(moves)
    for y in range(grid.height):
        for x in range(grid.width):
            if grid.blocked[y, x]:
                continue
            u = ws.index((x, y))
            for k, (dx, dy) in enumerate(moves):
                expected = segment_is_free(grid.blocked, x, y, x + dx, y + dy)
                assert move_is_free(ws.free, u, mt.ptr, mt.check, k) == expected, (x, y, dx, dy)


def test_workspace_index_round_trip():
    grid = GridMap.from_array(np.zeros((5, 9), bool))
    ws = workspace(grid)
    cells = np.array([[0, 0], [8, 4], [3, 2]])
    assert np.array_equal(ws.cells([ws.index(c) for c in cells]), cells)
    assert ws.index((0, 0)) == PAD * ws.wp + PAD
    assert workspace(grid) is ws


# -------------------------------------------------------------------------------------- A*
def test_start_equals_goal():
    grid = GridMap.from_ascii("...\n.#.\n...")
    for method in ("astar", "dijkstra"):
        r = plan(grid, (0, 0), (0, 0), method=method)
        assert r.success and r.path.tolist() == [[0, 0]] and r.length == 0.0


def test_no_corner_cutting():
    grid = GridMap.from_ascii(".#\n#.")
    r = plan(grid, (0, 0), (1, 1), method="astar")
    assert not r.success and "not reachable" in r.reason


def test_astar_detours_around_a_corner():
    grid = GridMap.from_ascii("..\n#.")
    r = plan(grid, (0, 0), (1, 1), method="astar")
    assert r.path.tolist() == [[0, 0], [1, 0], [1, 1]]
    assert r.length == pytest.approx(2.0)


def test_walled_off_goal_fails_at_once_for_every_method_512():
    """No path on 512x512: a failed result naming the reason, from the cached region labels
    (no search: nothing expanded), for every planner; a reachable goal in the same grid is
    still planned."""
    from planners.api import METHODS

    blocked = np.zeros((512, 512), bool)
    blocked[500:503, 500:503] = True
    blocked[501, 501] = False                         # goal enclosed by a ring of walls
    grid = GridMap.from_array(blocked)
    for method in METHODS:
        r = plan(grid, (3, 3), (501, 501), method=method)
        assert not r.success and r.path.shape == (0, 2), method
        assert "not reachable" in r.reason and "connected region" in r.reason, method
        assert r.expanded == 0, method
        ok = plan(grid, (3, 3), (498, 498), method=method)
        assert ok.success and ok.expanded > 0, method


def _bfs_region(blocked: np.ndarray, start: tuple[int, int]) -> set[tuple[int, int]]:
    """Cells reachable from ``start`` by the 8-neighbourhood without corner cutting (plain BFS)."""
    h, w = blocked.shape
    seen = {start}
    todo = [start]
    while todo:
        x, y = todo.pop()
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                nx, ny = x + dx, y + dy
                if (dx, dy) == (0, 0) or not (0 <= nx < w and 0 <= ny < h) or blocked[ny, nx]:
                    continue
                if dx and dy and (blocked[y, nx] or blocked[ny, x]):
                    continue                          # no corner cutting
                if (nx, ny) not in seen:
                    seen.add((nx, ny))
                    todo.append((nx, ny))
    return seen


def test_region_labels_equal_the_planners_connectivity():
    from planners.search.reachability import _LABELS, MAXSIZE, reachable, region_labels

    rng = np.random.default_rng(3)
    for _ in range(12):
        blocked = rng.random((15, 17)) < rng.uniform(0.2, 0.5)
        grid = GridMap.from_array(blocked)
        free = [tuple(int(v) for v in c[::-1]) for c in np.argwhere(~blocked)]
        if len(free) < 2:
            continue
        s = free[int(rng.integers(len(free)))]
        region = _bfs_region(blocked, s)
        for g in free:
            assert reachable(grid, s, g) == (g in region), (s, g)
        labels = region_labels(grid)
        assert labels is region_labels(grid)          # cached
        assert (labels[blocked] == 0).all() and (labels[~blocked] > 0).all()
    # the cache is bounded: many live grids keep at most MAXSIZE label arrays
    grids = [GridMap.from_array(np.zeros((4, 4), bool)) for _ in range(3 * MAXSIZE)]
    for grid in grids:
        reachable(grid, (0, 0), (3, 3))
    assert len(_LABELS) <= MAXSIZE
    from planners.grid import release_caches

    release_caches(grids[-1])                            # an env's close() frees the labels too
    assert id(grids[-1]) not in _LABELS and id(grids[-2]) in _LABELS


@pytest.mark.parametrize("cell, what", [((5, 0), "start"), ((2, 0), "start")])
def test_bad_start_names_the_cell(cell, what):
    grid = GridMap.from_ascii("..#\n...")
    with pytest.raises(ValueError, match=rf"{what} \(x={cell[0]}, y={cell[1]}\)"):
        plan(grid, cell, (0, 1), method="astar")
    with pytest.raises(ValueError, match=rf"goal \(x={cell[0]}, y={cell[1]}\)"):
        plan(grid, (0, 1), cell, method="bidirectional_astar")


def test_astar_rejects_bad_options():
    grid = GridMap.from_ascii("...")
    with pytest.raises(ValueError, match="unknown heuristic 'chebyshev'"):
        plan(grid, (0, 0), (2, 0), method="astar", heuristic="chebyshev")
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="weight must be a finite number >= 0"):
            plan(grid, (0, 0), (2, 0), method="astar", weight=bad)
    with pytest.raises(ValueError, match="neighbourhood must be 8 or 24"):
        plan(grid, (0, 0), (2, 0), method="dijkstra", neighbourhood=4)
    with pytest.raises(ValueError, match="unexpected keyword"):
        plan(grid, (0, 0), (2, 0), method="astar", colour="red")


def test_reused_buffers_give_identical_results():
    """Buffers are reset lazily by generation stamps: a query gives the same answer whatever
    ran on the grid before it."""
    grid, pairs = random_pairs(11, 60, 70, 0.25, 30)
    first = [plan(grid, s, g, method="astar") for s, g in pairs]
    for s, g in pairs[::3]:
        plan(grid, g, s, method="dijkstra", neighbourhood=24)
    again = [plan(GridMap.from_array(grid.blocked), s, g, method="astar") for s, g in pairs]
    second = [plan(grid, s, g, method="astar") for s, g in pairs]
    for a, b, c in zip(first, again, second, strict=True):
        assert a.success == b.success == c.success
        assert np.array_equal(a.path, b.path) and np.array_equal(a.path, c.path)
        assert a.expanded == b.expanded == c.expanded


@pytest.mark.parametrize("seed, size, density, reference, variant, lo, hi", [
    (5, 64, 0.3, "astar", {"method": "astar", "weight": 2.0}, 1.0, 2.0),        # bounded suboptimal
    (9, 40, 0.2, "dijkstra", {"method": "dijkstra", "neighbourhood": 24}, 0.0, 1.0),  # never longer
], ids=["weighted-astar", "dijkstra-24"])
def test_variant_length_is_bounded_by_the_8_neighbourhood_optimum(seed, size, density, reference, variant,
                                                                  lo, hi):
    """``lo · optimum <= variant's length <= hi · optimum`` on random pairs, and its paths are valid."""
    grid, pairs = random_pairs(seed, size, size, density, 20)
    for s, g, (opt, r) in solved_together(grid, pairs, {"method": reference}, variant):
        assert lo * opt.length - 1e-9 <= r.length <= hi * opt.length + 1e-9
        assert validate_path(grid.blocked, r.path, s, g)[0]


# -------------------------------------------------------------------------------------- BA*
def test_bidirectional_matches_astar_and_reports_meeting_node():
    grid, pairs = random_pairs(21, 64, 64, 0.3, 40)
    met = 0
    ba = {"method": "bidirectional_astar"}
    for s, g, (a, b, d) in solved_together(grid, pairs, {"method": "astar"}, ba, {**ba, "heuristic": "zero"}):
        assert b.length == pytest.approx(a.length, abs=1e-6)
        assert d.length == pytest.approx(a.length, abs=1e-6)
        assert b.info["cost"] == pytest.approx(b.length, abs=1e-9)
        assert validate_path(grid.blocked, b.path, s, g)[0]
        assert list(b.info["meeting_node"]) in b.path.tolist()
        assert b.expanded == b.info["expanded_forward"] + b.info["expanded_backward"]
        met += b.info["expanded_backward"] > 0
    assert met > 10                                   # both sides really search


def test_bidirectional_rejects_unknown_heuristic():
    with pytest.raises(ValueError, match="unknown heuristic 'manhattan'"):
        plan(GridMap.from_ascii("..."), (0, 0), (2, 0), method="bidirectional_astar",
             heuristic="manhattan")


# -------------------------------------------------------------------------- Floyd-A*, Theta*
def test_any_angle_planners_go_straight_on_an_open_grid():
    grid = GridMap.from_array(np.zeros((20, 30), bool))
    for method in ("floyd_astar", "theta_star"):
        r = plan(grid, (1, 2), (27, 13), method=method)
        assert r.path.tolist() == [[1, 2], [27, 13]], method
        assert r.length == pytest.approx(np.hypot(26, 11)) and r.turns == 0


def test_floyd_and_theta_shorten_astar_validly():
    grid, pairs = random_pairs(4, 64, 64, 0.25, 30)
    shorter = 0
    for s, g, (a, f, t) in solved_together(grid, pairs, {"method": "astar"}, {"method": "floyd_astar"},
                                           {"method": "theta_star"}):
        for r in (f, t):
            assert validate_path(grid.blocked, r.path, s, g)[0], r.method
            assert r.length <= a.length + 1e-9
        # Floyd keeps a subsequence of A*'s nodes, and never more turns
        astar_nodes = [tuple(p) for p in a.path.tolist()]
        positions = [astar_nodes.index(tuple(p)) for p in f.path.tolist()]
        assert positions == sorted(positions)
        assert f.turns <= a.turns
        assert f.info["astar_length"] == pytest.approx(a.length)
        shorter += t.length < a.length - 1e-6
    assert shorter > 10


def test_threads_sharing_a_grid_get_their_own_answers():
    """Queries on one grid from several threads queue on the workspace lock."""
    from concurrent.futures import ThreadPoolExecutor

    grid, pairs = random_pairs(13, 64, 64, 0.25, 24)
    methods = ["astar", "bidirectional_astar", "theta_star"]
    serial = [plan(grid, s, g, method=m) for s, g in pairs for m in methods]
    with ThreadPoolExecutor(4) as pool:
        threaded = list(pool.map(lambda job: plan(grid, *job[0], method=job[1]),
                                 [((s, g), m) for s, g in pairs for m in methods]))
    for a, b in zip(serial, threaded, strict=True):
        assert np.array_equal(a.path, b.path) and a.expanded == b.expanded


# ----------------------------------------------------------------------------- count_turns
@pytest.mark.parametrize("path, turns", [
    ([], 0),
    ([[0, 0]], 0),
    ([[0, 0], [3, 1]], 0),
    ([[0, 0], [1, 0], [2, 0], [5, 0]], 0),                     # collinear points are no turn
    ([[0, 0], [1, 0], [1, 0], [2, 0]], 0),                     # a repeated point is ignored
    ([[0, 0], [2, 1], [4, 2], [6, 3]], 0),                     # one knight direction
    ([[0, 0], [1, 0], [1, 1]], 1),                              # a right angle
    ([[0, 0], [1, 1], [2, 1]], 1),                              # 45 degrees counts too
    ([[0, 0], [2, 1], [3, 2], [5, 3]], 2),                      # alternating moves: each change
    ([[0, 0], [2, 0], [1, 0]], 1),                              # a reversal (collinear, opposite)
    ([[0, 0], [1, 0], [1, 1], [2, 1], [2, 2]], 3),              # a staircase
])
def test_count_turns(path, turns):
    from planners.geometry import count_turns

    assert count_turns(np.array(path, dtype=np.int64).reshape(-1, 2)) == turns


def test_count_turns_is_the_result_turns_for_every_planner():
    """``PlanResult.turns`` is ``count_turns`` of the returned path, whichever planner made it, and
    does not depend on the direction the path is read in or on floats versus cells."""
    from planners.api import METHODS
    from planners.geometry import count_turns

    grid = GridMap.from_ascii("..........\n...##.....\n...##..#..\n.......#..\n..........")
    for method in METHODS:
        r = plan(grid, (0, 0), (9, 4), method=method)
        assert r.turns == count_turns(r.path) == count_turns(r.path[::-1]), method
        assert count_turns(r.path.astype(float) * 0.5) == r.turns
