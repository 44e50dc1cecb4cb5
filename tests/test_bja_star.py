"""BJA* (paper §2.1): validity, completeness, the exact mode against an independent Dijkstra oracle,
the jump-point selection (Fig. 3), the meeting node (Fig. 4), the switches and bad options."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from planners import GridMap, load_scenarios, map_for_scenario, plan, segment_is_free, validate_path
from planners.result import PlanResult
from planners.search.bja_star import bja_star, bja_star_1, bja_star_2, move_masks
from planners.search.jump_points import select_jump_points
from planners.search.meeting_node import find_meeting_node
from planners.search.neighbourhoods import MOVES_24
from planners.search.straighten import DEFAULT_SLACK, straighten

VARIANTS = {"bja_star": bja_star, "bja_star_1": bja_star_1, "bja_star_2": bja_star_2}


# ----------------------------------------------------------------------------- the oracle
def _touches(x0: int, y0: int, x1: int, y1: int, cx: int, cy: int) -> bool:
    """Does the segment between the centres of (x0, y0) and (x1, y1) touch the closed square of cell
    (cx, cy)? Separating-axis test in doubled integer coordinates (exact, corners count)."""
    ax, ay, bx, by = 2 * x0 + 1, 2 * y0 + 1, 2 * x1 + 1, 2 * y1 + 1
    lo_x, hi_x, lo_y, hi_y = 2 * cx, 2 * cx + 2, 2 * cy, 2 * cy + 2
    if max(ax, bx) < lo_x or min(ax, bx) > hi_x or max(ay, by) < lo_y or min(ay, by) > hi_y:
        return False
    side = [(bx - ax) * (py - ay) - (by - ay) * (px - ax)
            for px in (lo_x, hi_x) for py in (lo_y, hi_y)]
    return not (all(v > 0 for v in side) or all(v < 0 for v in side))


def oracle_graph(blocked: np.ndarray, neighbourhood: int) -> csr_matrix:
    """Directed move graph built from scratch: the 8 or 24 moves, each legal only if every cell its
    segment touches is free; the outer 16 only from a cell whose 8 neighbours are all free."""
    h, w = blocked.shape
    rows, cols, vals = [], [], []

    def free(x: int, y: int) -> bool:
        return 0 <= x < w and 0 <= y < h and not blocked[y, x]

    for y in range(h):
        for x in range(w):
            if not free(x, y):
                continue
            open_area = all(free(x + dx, y + dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1))
            for dy in range(-2, 3):
                for dx in range(-2, 3):
                    outer = max(abs(dx), abs(dy)) == 2
                    if (dx, dy) == (0, 0) or (outer and (neighbourhood == 8 or not open_area)):
                        continue
                    cells = [(cx, cy) for cx in range(min(x, x + dx), max(x, x + dx) + 1)
                             for cy in range(min(y, y + dy), max(y, y + dy) + 1)
                             if _touches(x, y, x + dx, y + dy, cx, cy)]
                    if all(free(cx, cy) for cx, cy in cells):
                        rows.append(y * w + x)
                        cols.append((y + dy) * w + x + dx)
                        vals.append(float(np.hypot(dx, dy)))
    return csr_matrix((vals, (rows, cols)), shape=(h * w, h * w))


def random_grid(rng: np.random.Generator, h: int, w: int, density: float) -> np.ndarray:
    blocked = rng.random((h, w)) < density
    # a few solid blocks so open areas and obstacles on the S→G line both occur
    for _ in range(rng.integers(0, 3)):
        y, x = rng.integers(0, h), rng.integers(0, w)
        blocked[y:y + rng.integers(2, 6), x:x + rng.integers(2, 6)] = True
    return blocked


def two_free_cells(rng: np.random.Generator, blocked: np.ndarray):
    free = np.argwhere(~blocked)
    a, b = free[rng.choice(len(free), 2, replace=False)]
    return (int(a[1]), int(a[0])), (int(b[1]), int(b[0]))


@pytest.fixture(scope="module")
def oracle_cases():
    rng = np.random.default_rng(20251214)
    cases = []
    for i in range(40):
        h, w = int(rng.integers(6, 22)), int(rng.integers(6, 22))
        blocked = random_grid(rng, h, w, float(rng.uniform(0.0, 0.35)))
        if (~blocked).sum() < 2:
            continue
        s, g = two_free_cells(rng, blocked)
        nbh = 24 if i % 3 else 8
        dist = dijkstra(oracle_graph(blocked, nbh), indices=s[1] * w + s[0])[g[1] * w + g[0]]
        cases.append((blocked, s, g, nbh, float(dist)))
    return cases


# ----------------------------------------------------------------------------- exact = oracle
@pytest.mark.parametrize("bidirectional, jump_points, double_moves",
                         [(True, True, False), (True, False, False), (False, True, False),
                          (False, False, False), (True, True, True), (False, True, True)])
def test_exact_mode_equals_independent_dijkstra_oracle(oracle_cases, bidirectional, jump_points,
                                                       double_moves):
    """The oracle has all 24 moves: dropping the double moves must not change a cost."""
    reachable = 0
    for blocked, s, g, nbh, dist in oracle_cases:
        r = bja_star(GridMap.from_array(blocked), s, g, mode="exact", neighbourhood=nbh,
                     bidirectional=bidirectional, jump_points=jump_points, double_moves=double_moves)
        if np.isinf(dist):
            assert not r.success and "not reachable" in r.reason
            continue
        reachable += 1
        assert r.success, (s, g, nbh)
        assert validate_path(blocked, r.path, s, g) == (True, "ok")
        assert r.length == pytest.approx(dist, abs=1e-9), (s, g, nbh)
        assert r.info["cost"] == pytest.approx(dist, abs=1e-9)
    assert reachable >= 20


def test_beta_zero_exact_equals_oracle_and_beta_is_ignored_by_the_proof(oracle_cases):
    for blocked, s, g, nbh, dist in oracle_cases[:15]:
        grid = GridMap.from_array(blocked)
        r0 = bja_star(grid, s, g, mode="exact", beta=0.0, neighbourhood=nbh)
        r5 = bja_star(grid, s, g, mode="exact", beta=5.0, neighbourhood=nbh)
        assert r0.success == r5.success == np.isfinite(dist)
        if r0.success:
            assert r0.length == pytest.approx(dist, abs=1e-9)
            assert r5.length == pytest.approx(dist, abs=1e-9)


def with_links(graph: csr_matrix, links: np.ndarray, w: int) -> csr_matrix:
    """The oracle's move graph plus the jump links ``(x0, y0, x1, y1)`` of one query, both ways."""
    g = graph.tolil(copy=True)
    for x0, y0, x1, y1 in links.tolist():
        a, b = y0 * w + x0, y1 * w + x1
        g[a, b] = g[b, a] = float(np.hypot(x1 - x0, y1 - y0))
    return g.tocsr()


def _is_subsequence(short: np.ndarray, long: np.ndarray) -> bool:
    it = iter(map(tuple, long.tolist()))
    return all(c in it for c in map(tuple, short.tolist()))


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_fast_mode_complete_valid_and_never_below_the_optimum(oracle_cases, name):
    """The fast mode's *search* path never beats the neighbourhood's optimum without jump links,
    nor that of the neighbourhood plus the query's links with them (the default); the returned
    path is its key-node straightening: valid, never longer; without pass 3 (``slack=0``) a
    sub-sequence of it."""
    checked = 0
    for blocked, s, g, nbh, dist in oracle_cases:
        if name == "bja_star_1" and nbh == 8:
            continue                    # BJA*-1 fixes the 24-neighbourhood, BJA*-2 the 8 (its path
        grid = GridMap.from_array(blocked)          # is never below either optimum)
        opts = {"neighbourhood": nbh} if name == "bja_star" else {}
        plain = VARIANTS[name](grid, s, g, jump_links=False, **opts)
        r = VARIANTS[name](grid, s, g, **opts)
        for res in (plain, r):
            assert res.success == np.isfinite(dist), (name, s, g)
            if res.success:
                assert validate_path(blocked, res.path, s, g) == (True, "ok")
                assert res.expanded > 0 and res.generated >= res.expanded
                searched = res.info.get("search_path", res.path)
                assert ("search_path" in res.info) == (name != "bja_star_2")
                assert validate_path(blocked, searched, s, g) == (True, "ok")
                assert _is_subsequence(straighten(blocked, searched, slack=0.0), searched)
                assert res.length <= PlanResult(True, searched).length + 1e-9
        if not r.success:
            continue
        assert PlanResult(True, plain.info.get("search_path", plain.path)).length >= dist - 1e-9
        links = r.info.get("jump_links", np.empty((0, 4), np.int64))
        assert (name == "bja_star_2") == ("jump_links" not in r.info)
        w = blocked.shape[1]
        graph = with_links(oracle_graph(blocked, nbh), links, w)
        best = dist if len(links) == 0 else float(dijkstra(graph, indices=s[1] * w + s[0])[g[1] * w + g[0]])
        assert best <= dist + 1e-9
        assert PlanResult(True, r.info.get("search_path", r.path)).length >= best - 1e-9, (name, s, g)
        checked += 1
    assert checked >= (12 if name == "bja_star_1" else 20)      # BJA*-1: the 24-neighbourhood cases


def test_move_masks_follow_the_validity_and_open_area_rules():
    rng = np.random.default_rng(3)
    blocked = random_grid(rng, 14, 17, 0.25)
    mask = move_masks(blocked, 24)
    h, w = blocked.shape
    for y in range(h):
        for x in range(w):
            open_area = all(0 <= x + dx < w and 0 <= y + dy < h and not blocked[y + dy, x + dx]
                            for dx in (-1, 0, 1) for dy in (-1, 0, 1))
            for k, (dx, dy) in enumerate(MOVES_24.tolist()):
                legal = (not blocked[y, x] and segment_is_free(blocked, x, y, x + dx, y + dy)
                         and (k < 8 or open_area))
                assert bool((int(mask[y * w + x]) >> k) & 1) == legal, (x, y, dx, dy)
    assert not (move_masks(blocked, 8) >> 8).any()


# ----------------------------------------------------------------------------- Moving AI
def _sample(movingai_dir, per_map: int, seed: int):
    rng = np.random.default_rng(seed)
    for scen_path in sorted(movingai_dir.glob("*/*.scen")):
        grid = GridMap.from_movingai(map_for_scenario(scen_path))
        scen = load_scenarios(scen_path)
        for i in rng.choice(len(scen), min(per_map, len(scen)), replace=False):
            yield grid, scen[int(i)]


def test_complete_and_valid_on_sampled_movingai_scenarios(movingai_dir):
    count = 0
    for grid, sc in _sample(movingai_dir, 4, seed=7):
        exact = bja_star(grid, sc.start, sc.goal, mode="exact")
        assert exact.success and exact.length <= sc.optimal_length + 1e-3, sc
        for name, fn in VARIANTS.items():
            r = fn(grid, sc.start, sc.goal)
            assert r.success, (name, sc)
            assert validate_path(grid.blocked, r.path, sc.start, sc.goal) == (True, "ok")
            # the jump links are straight steps beyond the neighbourhood: the straight line S→G
            # bounds them; without them the neighbourhood's optimum does
            assert r.length >= np.hypot(sc.goal[0] - sc.start[0], sc.goal[1] - sc.start[1]) - 1e-9
            plain = fn(grid, sc.start, sc.goal, jump_links=False)
            assert PlanResult(True, plain.info.get("search_path", plain.path)).length >= exact.length - 1e-9
        count += 1
    assert count >= 40


def test_fast_mode_quality_is_bounded_on_a_movingai_sample(movingai_dir):
    """Fast-mode paths of BJA* and BJA*-1 are never more than 10 % above the Moving AI (octile)
    optimum, BJA*-2's (the 8-neighbourhood joined at the first meeting, no straightening) never
    more than 20 %, and BJA*'s median is at most the optimum (8 queries per map, seed 23)."""
    ratios = {name: [] for name in VARIANTS}
    for grid, sc in _sample(movingai_dir, 8, seed=23):
        if sc.optimal_length <= 0:
            continue
        for name, fn in VARIANTS.items():
            r = fn(grid, sc.start, sc.goal)
            assert r.success
            ratios[name].append(r.length / sc.optimal_length)
            bound = 1.2 if name == "bja_star_2" else 1.1
            assert r.length <= bound * sc.optimal_length + 1e-9, (name, sc)
    assert min(len(v) for v in ratios.values()) >= 60
    assert np.median(ratios["bja_star"]) <= 1.0


def test_fewer_nodes_and_turns_than_astar_on_fixed_queries(boston):
    """The 6 longest Boston_0_256 queries: BJA* expands at most half of A*'s nodes and makes at
    most 0.6x its turns (medians); its length is at most A*'s (median ratio), never 5 % more."""
    grid, scen = boston
    a = [plan(grid, s.start, s.goal, method="astar") for s in scen]
    b = [bja_star(grid, s.start, s.goal) for s in scen]
    assert np.median([r.expanded for r in b]) <= 0.5 * np.median([r.expanded for r in a])
    assert np.median([r.turns for r in b]) <= 0.6 * np.median([r.turns for r in a])
    ratios = [rb.length / ra.length for ra, rb in zip(a, b, strict=True)]
    assert np.median(ratios) <= 1.0 and max(ratios) <= 1.05


def test_exact_8_neighbourhood_reproduces_movingai_optimal_lengths(movingai_dir):
    for grid, sc in _sample(movingai_dir, 2, seed=11):
        if grid.width * grid.height > 70_000:
            continue        # keep the test short: the small maps suffice here
        r = bja_star(grid, sc.start, sc.goal, mode="exact", neighbourhood=8)
        assert r.success and r.length == pytest.approx(sc.optimal_length, abs=1e-3), sc


def test_no_path_fails_promptly_on_512x512():
    blocked = np.zeros((512, 512), bool)
    blocked[300:305, 300:305] = True
    blocked[302, 302] = False                        # the goal, walled in
    grid = GridMap.from_array(blocked)
    for fn in VARIANTS.values():
        r = fn(grid, (10, 10), (302, 302))
        assert not r.success and "not reachable" in r.reason
        assert r.expanded <= 2 * 512 * 512
    r = bja_star(grid, (10, 10), (302, 302), mode="exact")
    assert not r.success


# ----------------------------------------------------------------------------- §2.1.2 jump points
def _row(text: str) -> np.ndarray:
    return GridMap.from_ascii(text).blocked


def test_jump_points_free_line_gets_one_at_the_midpoint():
    blocked = _row("." * 11)
    sel = select_jump_points(blocked, (0, 0), (10, 0))
    assert sel.runs.shape == (0, 2) and np.isnan(sel.d2) and np.isnan(sel.d3)
    assert sel.jump_points.tolist() == [[5, 0]]


def test_jump_points_fig3_open_and_dense_stretches():
    # S . . . . . . # # . # . # # . . . . . G : an open stretch, dense obstacles, an open stretch
    line = "......." + "##.#.##" + "......"
    blocked = _row(line)
    sel = select_jump_points(blocked, (0, 0), (len(line) - 1, 0))
    assert sel.runs.tolist() == [[7, 8], [10, 10], [12, 13]]
    assert sel.flanks.tolist() == [[[6, 0], [9, 0]], [[9, 0], [11, 0]], [[11, 0], [14, 0]]]
    assert sel.d1 == pytest.approx([3.0, 2.0, 3.0])
    assert sel.d2 == pytest.approx(6.0)          # S to the free cell in front of the first run
    assert sel.d3 == pytest.approx(5.0)          # the free cell behind the last run to G
    assert sel.stretches.tolist() == [[0, 6], [9, 9], [11, 11], [14, 19]]
    assert sel.spans.tolist() == [7.0, 1.0, 1.0, 6.0] and sel.open.tolist() == [True, False, False, True]
    assert sel.jump_points.tolist() == [[3, 0], [16, 0]]     # midpoints of the two open stretches


def test_jump_threshold_decides_what_is_open():
    blocked = _row("...#...#.")
    loose = select_jump_points(blocked, (0, 0), (8, 0), threshold=3)
    assert loose.jump_points.tolist() == [[1, 0], [5, 0]]
    strict = select_jump_points(blocked, (0, 0), (8, 0), threshold=4)
    assert strict.jump_points.tolist() == []
    with pytest.raises(ValueError, match="jump_threshold"):
        select_jump_points(blocked, (0, 0), (8, 0), threshold=0)


def test_jump_points_on_a_diagonal_line_lie_on_the_supercover():
    blocked = np.zeros((12, 12), bool)
    blocked[5:7, 5:7] = True
    sel = select_jump_points(blocked, (0, 0), (11, 11))
    line = {tuple(c) for c in sel.line.tolist()}
    assert len(sel.runs) == 1 and len(sel.jump_points) == 2
    for j in sel.jump_points.tolist():
        assert tuple(j) in line and not blocked[j[1], j[0]]
    # ordered from S to G
    assert sel.jump_points[0].sum() < sel.jump_points[1].sum()


# ----------------------------------------------------------------------------- §2.1.3 meeting node
def test_meeting_node_fig4a_midpoint_free():
    blocked = np.zeros((9, 21), bool)
    m = find_meeting_node(blocked, (0, 4), (20, 4))
    assert m.cell == (10, 4) and m.radius == 0.0


def test_meeting_node_fig4b_i_within_the_first_circle():
    blocked = np.zeros((31, 31), bool)
    blocked[12:19, 12:19] = True                      # midpoint (15, 15) inside a 7x7 block
    m = find_meeting_node(blocked, (0, 15), (30, 15), step=10)
    assert m.radii[:2] == [0.0, 10.0]                 # one step of m = 10 suffices ...
    assert m.radius <= 10.0 and not blocked[m.cell[1], m.cell[0]]
    free = np.argwhere(~blocked)[:, ::-1]
    nearest = np.hypot(free[:, 0] - 15, free[:, 1] - 15).min()
    assert np.hypot(m.cell[0] - 15, m.cell[1] - 15) <= nearest + 1.0   # ... then halving tightens it
    # of the nearest ring, the smallest Manhattan substitution value |S-L| + |L-G|: on the S-G row
    assert m.cell in {(11, 15), (19, 15)}


def test_meeting_node_fig4b_ii_grows_the_circle():
    blocked = np.zeros((61, 61), bool)
    blocked[5:56, 5:56] = True                         # midpoint (30, 30) deep inside: 26 cells to free
    m = find_meeting_node(blocked, (0, 30), (60, 30), step=10)
    assert m.radii[:4] == [0.0, 10.0, 20.0, 30.0]      # m1 = 10, m2 = 20, m3 = 30
    assert 26.0 <= m.radius < 27.0 and not blocked[m.cell[1], m.cell[0]]
    assert m.cell in {(4, 30), (56, 30)}


def test_meeting_node_guides_the_bidirectional_search():
    blocked = np.zeros((21, 41), bool)
    blocked[3:18, 18:23] = True                        # a block on the midpoint of S-G
    grid = GridMap.from_array(blocked)
    for weight in (0.0, 0.5, 1.0):                     # λ: how strongly M guides each side
        r = bja_star(grid, (0, 10), (40, 10), meeting_weight=weight)
        mx, my = r.info["meeting_node"]
        way_points = {tuple(c) for c in r.info["intervals"]["heuristic_forward"]}
        assert not blocked[my, mx] and (mx, my) in way_points
        assert validate_path(blocked, r.path, (0, 10), (40, 10)) == (True, "ok")
        assert r.info["meeting_weight"] == weight


def test_meeting_weight_pulls_the_search_towards_m(den, boston):
    """λ = 1 makes each side head for M first (§2.1.3): the search's path passes M at least as
    close as with λ = 0 on every query, and closer on some."""
    for grid, scen in (den, boston):
        closer = 0
        for sc in scen:
            dist = {}
            for lam in (0.0, 1.0):
                r = bja_star(grid, sc.start, sc.goal, meeting_weight=lam)
                assert r.success and validate_path(grid.blocked, r.path, sc.start, sc.goal) == (True, "ok")
                m = np.asarray(r.info["meeting_node"])
                dist[lam] = float(np.hypot(*(r.info["search_path"] - m).T).min())
            assert dist[1.0] <= dist[0.0] + 1e-9, sc
            closer += dist[1.0] < dist[0.0] - 1e-9
        assert closer >= 1


# ----------------------------------------------------------------------------- switches
def _longest_six(movingai_dir, family: str, name: str):
    """A Moving AI map and its six longest scenarios."""
    grid = GridMap.from_movingai(movingai_dir / family / f"{name}.map")
    scen = sorted(load_scenarios(movingai_dir / family / f"{name}.map.scen"), key=lambda s: -s.optimal_length)
    return grid, scen[:6]


@pytest.fixture(scope="module")
def den(movingai_dir):
    return _longest_six(movingai_dir, "dao", "den312d")


@pytest.fixture(scope="module")
def boston(movingai_dir):
    return _longest_six(movingai_dir, "street", "Boston_0_256")


def test_switches_change_behaviour(den):
    grid, scen = den
    sc = scen[0]
    full = bja_star(grid, sc.start, sc.goal)
    one = bja_star_1(grid, sc.start, sc.goal)
    two = bja_star_2(grid, sc.start, sc.goal)
    assert len(full.info["jump_points"]) > 0 and full.info["meeting_node"] is not None
    assert len(one.info["jump_points"]) > 0 and one.info["meeting_node"] is None
    assert len(two.info["jump_points"]) == 0 and two.info["meeting_node"] is not None
    assert "heuristic_backward" not in one.info["intervals"]
    assert len({(r.expanded, r.generated) for r in (full, one, two)}) == 3
    for r in (full, one, two):
        assert validate_path(grid.blocked, r.path, sc.start, sc.goal) == (True, "ok")


def test_bja_star_2_never_reports_jump_points(oracle_cases):
    for blocked, s, g, _, _ in oracle_cases[:10]:
        r = bja_star_2(GridMap.from_array(blocked), s, g)
        assert r.info["jump_points"].shape == (0, 2) and r.info["jump_selection"] is None


def test_neighbourhood_switch_and_open_area_moves():
    grid = GridMap.from_array(np.zeros((13, 13), bool))
    r24 = bja_star(grid, (1, 1), (11, 6), mode="exact")
    r8 = bja_star(grid, (1, 1), (11, 6), mode="exact", neighbourhood=8)
    fast = bja_star(grid, (1, 1), (11, 6), jump_links=False, straighten=False)
    steps = {name: np.abs(np.diff(r.path, axis=0)).max(axis=1) for name, r in
             (("24", r24), ("8", r8), ("fast", fast))}
    assert steps["24"].max() == 2 and steps["fast"].max() == 2 and steps["8"].max() == 1
    # with the jump links (the default) the free line S→G is two straight steps by way of its jump
    # point, and the search expands only those three nodes' worth
    linked = bja_star(grid, (1, 1), (11, 6), straighten=False)
    assert linked.info["jump_points"].tolist() == [[6, 3]]
    assert linked.info["jump_links"].tolist() == [[1, 1, 6, 3], [11, 6, 6, 3]]
    assert linked.path.tolist() == [[1, 1], [6, 3], [11, 6]]
    assert linked.length == pytest.approx(np.hypot(5, 2) + np.hypot(5, 3))
    assert linked.expanded <= 3
    # ... and the straightening (the default) keeps the key nodes only: S and G, one chord
    straight = bja_star(grid, (1, 1), (11, 6))
    assert straight.path.tolist() == [[1, 1], [11, 6]] and straight.turns == 0
    assert straight.info["search_path"].tolist() == linked.path.tolist()
    assert r24.length == pytest.approx(5 * np.sqrt(5))            # five (2, 1) moves, no turn
    assert r24.turns == 0 and r8.turns >= 1 and r8.length > r24.length
    # from a corner cell (neighbours outside the map) only the inner 8 moves are allowed
    corner = bja_star(grid, (0, 0), (10, 5), mode="exact")
    assert np.abs(corner.path[1] - corner.path[0]).max() == 1


def _mean_line_distance(r, s, g) -> float:
    """Mean distance of the nodes a search closed (both sides) from the segment S→G (Eq. 4's d_n)."""
    from planners.geometry import point_segment_distance

    back = r.info.get("expanded_backward", np.empty((0, 2), int))
    cells = np.concatenate([r.info["expanded_forward"], back])
    return float(np.mean([point_segment_distance(x, y, s[0], s[1], g[0], g[1]) for x, y in cells.tolist()]))


def test_penalty_term_keeps_the_search_near_the_line_sg(den, boston):
    """The penalty term C_i (Eq. 5) grows with the distance from S→G: a larger β closes nodes
    nearer the line, on average over each map's queries."""
    for grid, scen in (den, boston):
        mean = {}
        for beta in (0.0, 0.5, 3.0):
            mean[beta] = np.mean([_mean_line_distance(bja_star(grid, sc.start, sc.goal, beta=beta,
                                                               record_expanded=True), sc.start, sc.goal)
                                  for sc in scen])
        assert mean[3.0] < mean[0.0] and mean[0.5] < mean[0.0]


def test_weight_trades_nodes_for_search_path_length(den, boston):
    """A larger adaptive weight w is greedier: fewer nodes expanded, a search path no shorter
    (totals over each map's queries, w = 1, 1.5, 2, 3)."""
    for grid, scen in (den, boston):
        nodes, lengths = [], []
        for w in (1.0, 1.5, 2.0, 3.0):
            rs = [bja_star(grid, sc.start, sc.goal, weight=w) for sc in scen]
            nodes.append(sum(r.expanded for r in rs))
            lengths.append(sum(PlanResult(True, r.info["search_path"]).length for r in rs))
        assert nodes == sorted(nodes, reverse=True) and nodes[-1] < nodes[0]
        assert lengths == sorted(lengths) and lengths[-1] > lengths[0]


def test_jump_links_cut_expansions_along_open_stretches(movingai_dir):
    """The jump links cross an open stretch of S→G in one step (§2.1.2): on open maps the search
    expands fewer nodes with them than without (an empty grid; the 10 longest arena queries)."""
    empty = GridMap.from_array(np.zeros((40, 60), bool))
    linked = bja_star(empty, (2, 3), (57, 35)).expanded
    assert linked < bja_star(empty, (2, 3), (57, 35), jump_links=False).expanded
    grid = GridMap.from_movingai(movingai_dir / "dao" / "arena.map")
    scen = sorted(load_scenarios(movingai_dir / "dao" / "arena.map.scen"),
                  key=lambda s: -s.optimal_length)[:10]
    with_links = [bja_star(grid, s.start, s.goal).expanded for s in scen]
    without = [bja_star(grid, s.start, s.goal, jump_links=False).expanded for s in scen]
    assert sum(with_links) < sum(without)


def test_straightening_never_lengthens_and_cuts_turns(den, boston):
    """The key-node straightening: per query no longer and no more turns than the search's path,
    and fewer turns in total."""
    for grid, scen in (den, boston):
        for sc in scen:
            r = bja_star(grid, sc.start, sc.goal)
            raw = bja_star(grid, sc.start, sc.goal, straighten=False)
            assert np.array_equal(raw.path, r.info["search_path"])       # the same search
            assert r.length <= raw.length + 1e-9 and r.turns <= raw.turns
        assert sum(bja_star(grid, s.start, s.goal).turns for s in scen) < \
            sum(bja_star(grid, s.start, s.goal, straighten=False).turns for s in scen)


def test_pair_merging_trades_a_little_length_for_turns(den, boston):
    """Pass 3 of the straightening: valid, never more turns than passes 1-2, at most ``slack``
    longer than them and never longer than the search's path; fewer turns in total."""
    fewer = 0
    for grid, scen in (den, boston):
        for sc in scen:
            searched = bja_star(grid, sc.start, sc.goal).info["search_path"]
            two = PlanResult(True, straighten(grid.blocked, searched, slack=0.0))
            three = PlanResult(True, straighten(grid.blocked, searched))
            assert validate_path(grid.blocked, three.path, sc.start, sc.goal) == (True, "ok")
            assert three.turns <= two.turns
            budget = min((1 + DEFAULT_SLACK) * two.length, PlanResult(True, searched).length)
            assert three.length <= budget + 1e-9
            fewer += two.turns - three.turns
    assert fewer > 0


def test_results_are_deterministic_across_reused_buffers(den):
    grid, scen = den
    a1 = bja_star(grid, scen[0].start, scen[0].goal)
    bja_star(grid, scen[1].start, scen[1].goal, mode="exact")
    bja_star(GridMap.from_array(np.zeros((5, 5), bool)), (0, 0), (4, 4))
    a2 = bja_star(grid, scen[0].start, scen[0].goal)
    assert np.array_equal(a1.path, a2.path) and (a1.expanded, a1.generated) == (a2.expanded, a2.generated)


def test_start_equals_goal_and_plan_entry_point():
    grid = GridMap.from_ascii("....\n.##.\n....")
    r = plan(grid, (0, 0), (0, 0), method="bja_star")
    assert r.success and r.path.tolist() == [[0, 0]] and r.length == 0.0
    for method in VARIANTS:
        r = plan(grid, (0, 1), (3, 1), method=method)
        assert r.success and r.method == method
        assert validate_path(grid.blocked, r.path, (0, 1), (3, 1)) == (True, "ok")


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("options, match", [
    ({"foo": 1}, "unknown option"),
    ({"neighbourhood": 16}, "neighbourhood"),
    ({"mode": "slow"}, "mode"),
    ({"beta": -1.0}, "beta"),
    ({"epsilon": float("nan")}, "epsilon"),
    ({"epsilon": 3.0, "d_cap": 2.0}, "d_cap"),
    ({"jump_threshold": 0}, "jump_threshold"),
    ({"meeting_step": 0}, "meeting_step"),
    ({"heuristic": "chebyshev"}, "heuristic"),
    ({"mode": "exact", "heuristic": "manhattan"}, "admissible"),
    ({"mode": "exact", "weight": 2.0}, "weight"),
    ({"bidirectional": "yes"}, "bidirectional"),
    ({"alternation": "random"}, "alternation"),
    ({"meeting_weight": 1.5}, "meeting_weight"),
    ({"meeting_weight": "strong"}, "meeting_weight"),
    ({"double_moves": 1}, "double_moves"),
    ({"weight": True}, "weight"),
    ({"straighten": "yes"}, "straighten"),
    ({"record_expanded": 1}, "record_expanded"),
])
def test_bad_options_raise_value_error(options, match):
    grid = GridMap.from_array(np.zeros((6, 6), bool))
    with pytest.raises(ValueError, match=match):
        bja_star(grid, (0, 0), (5, 5), **options)


def test_remembered_options_still_reject_a_bool_for_a_number():
    grid = GridMap.from_array(np.zeros((8, 8), bool))
    assert bja_star(grid, (0, 0), (7, 7), weight=1).success       # remembered as valid ...
    with pytest.raises(ValueError, match="weight"):
        bja_star(grid, (0, 0), (7, 7), weight=True)              # ... True == 1 must not hit it


def test_double_moves_switch_changes_the_path_not_its_cost():
    grid = GridMap.from_array(np.zeros((30, 30), bool))
    with_double = bja_star(grid, (2, 15), (27, 15), mode="exact", double_moves=True)
    without = bja_star(grid, (2, 15), (27, 15), mode="exact", double_moves=False)
    assert with_double.length == pytest.approx(without.length, abs=1e-9) == 25.0
    assert (np.abs(np.diff(with_double.path, axis=0)) == [2, 0]).all(axis=1).any()
    assert not any((abs(dx), abs(dy)) in {(2, 0), (0, 2), (2, 2)} for dx, dy in np.diff(without.path, axis=0))


def test_ablations_refuse_to_undo_their_configuration():
    grid = GridMap.from_array(np.zeros((6, 6), bool))
    with pytest.raises(ValueError, match="bja_star_1 fixes bidirectional"):
        bja_star_1(grid, (0, 0), (5, 5), bidirectional=True)
    with pytest.raises(ValueError, match="bja_star_2 fixes jump_points"):
        bja_star_2(grid, (0, 0), (5, 5), jump_points=True)
    with pytest.raises(ValueError, match="bja_star_2 fixes neighbourhood=8"):
        bja_star_2(grid, (0, 0), (5, 5), neighbourhood=24)
    with pytest.raises(ValueError, match="bja_star_1 fixes straighten=True"):
        bja_star_1(grid, (0, 0), (5, 5), straighten=False)


def test_blocked_or_outside_cells_are_named():
    grid = GridMap.from_ascii("..#\n...")
    with pytest.raises(ValueError, match=r"goal \(x=2, y=0\) is a blocked cell"):
        bja_star(grid, (0, 0), (2, 0))
    with pytest.raises(ValueError, match=r"start \(x=9, y=0\) is outside"):
        bja_star(grid, (9, 0), (0, 0))


# ----------------------------------------------------------------------------- robustness
def test_unreachable_meeting_node_still_meets_where_s_and_g_connect():
    blocked = np.zeros((21, 41), bool)
    blocked[6:15, 16:25] = True
    blocked[10, 20] = False                             # a free cell walled in at the midpoint
    grid = GridMap.from_array(blocked)
    for fn in (bja_star, bja_star_2):
        r = fn(grid, (0, 10), (40, 10))
        assert r.info["meeting_node"] == (20, 10)       # M is the enclosed cell ...
        assert r.success                                 # ... and the frontiers meet elsewhere
        assert validate_path(blocked, r.path, (0, 10), (40, 10)) == (True, "ok")
        assert (20, 10) not in {tuple(c) for c in r.path.tolist()}


def test_buffers_shared_with_other_planners_give_identical_results():
    """BJA* runs on the grid's shared workspace (the buffers A* and BA* use too): queries of other
    planners in between must not change a single node of its searches."""
    blocked = random_grid(np.random.default_rng(5), 40, 40, 0.2)
    grid = GridMap.from_array(blocked)
    rng = np.random.default_rng(6)
    pairs = [two_free_cells(rng, blocked) for _ in range(6)]
    ref = [(bja_star(grid, s, g, mode=m), m) for s, g in pairs for m in ("fast", "exact")]
    for (r, m), (s, g) in zip(ref, [p for p in pairs for _ in range(2)], strict=True):
        plan(grid, g, s, method="astar")
        plan(grid, g, s, method="bidirectional_astar")
        again = bja_star(grid, s, g, mode=m)
        assert again.success == r.success and again.expanded == r.expanded
        assert np.array_equal(again.path, r.path)


@pytest.mark.parametrize("options", [{"weight": 1.1}, {"alternation": "cardinality"},
                                     {"heuristic": "manhattan"}, {"heuristic": "euclidean"}])
def test_fast_mode_options_stay_valid_and_change_the_search(den, options):
    grid, scen = den
    base = [bja_star(grid, s.start, s.goal) for s in scen]
    other = [bja_star(grid, s.start, s.goal, **options) for s in scen]
    for s, r in zip(scen, other, strict=True):
        assert r.success and validate_path(grid.blocked, r.path, s.start, s.goal) == (True, "ok")
    assert [r.expanded for r in base] != [r.expanded for r in other]


def test_threads_sharing_a_grid_get_the_sequential_results():
    """The per-grid buffers are held under the workspace's lock: concurrent queries on one grid
    queue up and return exactly what they return one after another."""
    from concurrent.futures import ThreadPoolExecutor

    blocked = random_grid(np.random.default_rng(11), 48, 48, 0.2)
    grid = GridMap.from_array(blocked)
    rng = np.random.default_rng(12)
    pairs = [two_free_cells(rng, blocked) for _ in range(16)]
    ref = [bja_star(grid, s, g) for s, g in pairs]
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda p: bja_star(grid, *p), pairs))
    for r, o in zip(ref, got, strict=True):
        assert r.success == o.success and r.expanded == o.expanded
        assert np.array_equal(r.path, o.path)


def test_jump_links_join_open_stretch_ends_to_their_jump_points_legally():
    rng = np.random.default_rng(11)
    seen = 0
    for _ in range(30):
        blocked = random_grid(rng, 24, 24, 0.15)
        if (~blocked).sum() < 2:
            continue
        s, g = two_free_cells(rng, blocked)
        r = bja_star(GridMap.from_array(blocked), s, g)
        sel = r.info["jump_selection"]
        ends = {tuple(sel.line[i]) for pair in sel.stretches[sel.open] for i in pair}
        jumps = {tuple(j) for j in sel.jump_points.tolist()}
        for x0, y0, x1, y1 in r.info["jump_links"].tolist():
            seen += 1
            assert (x0, y0) in ends and (x1, y1) in jumps
            assert max(abs(x1 - x0), abs(y1 - y0)) > 2
            assert segment_is_free(blocked, x0, y0, x1, y1)
    assert seen >= 10
    with pytest.raises(ValueError, match="jump_links"):
        bja_star(GridMap.from_array(np.zeros((5, 5), bool)), (0, 0), (4, 4), jump_links="yes")


def test_dominated_move_table_is_the_triangle_inequality():
    """Each skipped move k of u (entered by kp) lands on the parent or on one move k2 of it, and
    the byte look-ups give the same masks as the pairs."""
    from planners.search.bja_star import _DOM_BYTES, _DOM_PAIRS, _DOM_PTR, _MOVE_AT

    moves = MOVES_24.tolist()
    rng = np.random.default_rng(5)
    for kp, (px, py) in enumerate(moves):
        pairs = _DOM_PAIRS[_DOM_PTR[kp]:_DOM_PTR[kp + 1]].tolist()
        for k, k2 in pairs:
            ex, ey = px + moves[k][0], py + moves[k][1]
            if k2 < 0:
                assert (ex, ey) == (0, 0)
            else:
                assert moves[k2] == [ex, ey] and _MOVE_AT[(ey + 2) * 5 + ex + 2] == k2
                assert np.hypot(px, py) + np.hypot(*moves[k]) >= np.hypot(ex, ey) - 1e-12
        for pbits in rng.integers(0, 2**24, 20).tolist():
            want = 0
            for k, k2 in pairs:
                if k2 < 0 or pbits >> k2 & 1:
                    want |= 1 << k
            got = (_DOM_BYTES[kp, 0, pbits & 255] | _DOM_BYTES[kp, 1, pbits >> 8 & 255]
                   | _DOM_BYTES[kp, 2, pbits >> 16 & 255] | _DOM_BYTES[kp, 3, 0])
            assert int(got) == want


def test_sweep_grid_holds_valid_options():
    """The parameter sweep leaves out invalid combinations, and its default grid holds valid options."""
    import runpy
    from pathlib import Path

    sweep = runpy.run_path(str(Path(__file__).resolve().parents[1] / "benchmarks" / "bja_star_sweep.py"))
    configs = sweep["configurations"]({"epsilon": [2.0, 8.0], "d_cap": [6.0, 10.0], "beta": [0.1]})
    assert {"epsilon": 8.0, "d_cap": 6.0, "beta": 0.1} not in configs and len(configs) == 3
    for opt in sweep["configurations"](sweep["GRID"]):
        bja_star(GridMap.from_array(np.zeros((4, 4), bool)), (0, 0), (3, 3), **opt)   # all valid


def test_sweep_tunes_off_the_report_set():
    """The sweep's tuning scenarios share no start/goal pair with the report set of the planner
    benchmarks (the REPORT_PER_MAP longest scenarios of each Moving AI map, as planning.py and
    bja_star.py select them), and its held-out set is exactly that report set."""
    import runpy
    from pathlib import Path
    from types import SimpleNamespace

    bench = Path(__file__).resolve().parents[1] / "benchmarks"
    sweep = runpy.run_path(str(bench / "bja_star_sweep.py"))
    planning = runpy.run_path(str(bench / "planning.py"))
    bja_bench = runpy.run_path(str(bench / "bja_star.py"))
    report_n = planning["REPORT_PER_MAP"]
    assert report_n == 50 == sweep["REPORT_PER_MAP"]      # issue 10 item 2: the 50 longest

    def pairs(scenarios):
        return {frozenset((tuple(s.start), tuple(s.goal))) for s in scenarios}

    tuned = 0
    for _family, _map_path, scen_path in planning["map_suite"]():
        scenarios = load_scenarios(scen_path)
        split = sweep["split_scenarios"](scenarios, 50)
        report = planning["longest"](scenarios, report_n)
        assert split["held_out"] == report
        assert pairs(report) == pairs(bja_bench["longest"](scen_path, report_n))
        assert not pairs(split["tune"]) & pairs(report), scen_path.name
        assert len(split["tune"]) == min(50, max(0, len(scenarios) - report_n))
        assert all(t.optimal_length <= report[-1].optimal_length for t in split["tune"])
        tuned += bool(split["tune"])
    assert tuned >= 9                                    # every map but empty-8-8 is tuned on

    # a query of the report set repeated further down the ranking (either way round) is skipped
    ranked = [SimpleNamespace(start=(i, 0), goal=(0, i), optimal_length=1000.0 - i) for i in range(report_n)]
    dup = SimpleNamespace(start=(0, 3), goal=(3, 0), optimal_length=10.0)
    other = SimpleNamespace(start=(1, 1), goal=(2, 2), optimal_length=5.0)
    split = sweep["split_scenarios"]([*ranked, dup, other], 50)
    assert split["tune"] == [other] and split["held_out"] == ranked
