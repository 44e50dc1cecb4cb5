"""BJADWAPlanner (BJA* + post-processing + improved DWA), driven in the env's world.

The closed loops run the planner in :class:`bjadwa_env.core.physics.World` (pymunk contacts) with
:class:`bjadwa_env.core.traffic.Traffic` moving the discs, stepped in the env's order: the movers'
velocities, the bicycle model, the pymunk step, the contact query.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from bjadwa_env.config import TrafficConfig
from bjadwa_env.core.physics import World
from bjadwa_env.core.placement import patrol_lanes
from bjadwa_env.core.traffic import DISC, PATROL, Lanes, Traffic
from planners import BJADWAPlanner, FusionConfig, GridMap, VehicleParams
from planners.dwa import static_distance
from planners.fusion.global_path import narrow_cells
from planners.smoothing import relax_path, resample_polyline
from planners.vehicle import step_state

VEH = VehicleParams()


def patrol_discs(lines: list[tuple[float, float, float, float]], speeds: list[float],
                 radii: list[float]) -> Traffic:
    """Discs patrolling the straight ``lines`` ``(x0, y0, x1, y1)`` from their first end, each at
    its constant speed (a speed of 0: it stands there)."""
    lanes = Lanes.build([(*ln, PATROL) for ln in lines])
    m = len(lines)
    ext = np.column_stack([np.asarray(radii, dtype=np.float64).reshape(m), np.zeros(m)])
    traffic = Traffic(lanes, np.arange(m), np.full(m, DISC), ext, TrafficConfig())
    for i in range(m):
        traffic.place(i, 0.0, speeds[i], speeds[i])
    return traffic


@dataclass
class Run:
    """A closed-loop episode: ``states (T+1, 5)``, ``mover_positions (T+1, M, 2)``, the outcome."""

    states: np.ndarray
    mover_positions: np.ndarray
    success: bool
    collision: str
    collision_ego_moving: bool
    dt: float

    @property
    def time_to_goal(self) -> float:
        return (len(self.states) - 1) * self.dt if self.success else float("nan")


def drive(grid: GridMap, start: list[float], goal: list[float], planner, traffic: Traffic | None = None,
          max_time: float = 60.0) -> Run:
    """Drive ``planner`` (anything with ``vehicle``, ``dt``, ``reset`` and ``step``) from ``start``
    ``(x, y, φ)`` to ``goal`` in the env's world; ends at the goal, on a contact or after ``max_time``."""
    traffic = traffic if traffic is not None else patrol_discs([], [], [])
    veh, dt = planner.vehicle, planner.dt
    half = (0.5 * veh.length, 0.5 * veh.width)
    limits = veh.as_array()
    state = np.zeros(5)
    state[:3] = start
    world = World(grid, veh.length, veh.width, traffic)
    world.sync(state, traffic)
    planner.reset(state, np.asarray(goal, dtype=np.float64))
    states, mpos = [state.copy()], [traffic.pos.copy()]
    success, collision, moving = False, "none", False
    for _ in range(int(np.ceil(max_time / dt))):
        out = planner.step(state, traffic.snapshot())
        if out.done:
            success = True
            break
        traffic.update(state, half, dt)
        step_state(state, out.command[0], out.command[1], limits, dt, state)
        world.step(state, traffic, dt)
        states.append(state.copy())
        mpos.append(traffic.pos.copy())
        hit_static, hit_moving = world.ego_contacts()
        if hit_static or hit_moving:
            collision = "moving" if hit_moving else "static"
            moving = abs(state[3]) > 1e-3
            break
    return Run(np.array(states), np.array(mpos), success and collision == "none", collision, moving, dt)


def crossing_grid() -> GridMap:
    """A 20 m x 20 m block map: an east-west road (y in [9, 11]) and a north-south side street."""
    b = np.ones((40, 40), bool)
    b[18:22, :] = False
    b[:, 11:15] = False
    return GridMap(b, 0.5)


def block_grid() -> GridMap:
    text = """
    ....................
    ....................
    ..###.....###.......
    ..###.....###..###..
    ..........###..###..
    ....................
    .....####...........
    .....####.....##....
    ..............##....
    ..##..........##....
    ..##....###.........
    ........###.........
    ....................
    .............####...
    ..####.......####...
    ..####..............
    ....................
    .........###........
    .........###........
    ....................
    """
    return GridMap.from_ascii("\n".join(ln.strip() for ln in text.strip().splitlines()), 1.0)


def test_config_errors():
    with pytest.raises(ValueError, match="global_method"):
        FusionConfig(global_method="dfs")
    with pytest.raises(ValueError, match="replan_deviation"):
        FusionConfig(replan_deviation=0.0)
    with pytest.raises(ValueError, match="GridMap"):
        BJADWAPlanner(np.zeros((3, 3)))


def test_reference_path_is_bja_star_post_processed_and_clear():
    grid = block_grid()
    planner = BJADWAPlanner(grid, VEH)
    start, goal = np.array([0.5, 0.5]), np.array([19.5, 19.5])
    path = planner.plan_reference(start, goal)
    assert path is not None
    assert np.allclose(path[0], start) and np.allclose(path[-1], goal)
    assert np.hypot(*np.diff(path, axis=0).T).max() <= 0.25 + 1e-9
    for p in path:
        d, _ = static_distance(grid.blocked, 1.0, grid.clearance, p[0], p[1], 1.0)
        assert d > 0.0


def test_relaxation_never_brings_the_path_closer_to_obstacles():
    grid = block_grid()
    raw = resample_polyline(BJADWAPlanner(grid, VEH, config=FusionConfig(relax_clearance=0.0))
                            .plan_reference(np.array([0.5, 0.5]), np.array([19.5, 19.5])), 0.25)
    relaxed = relax_path(grid, raw, 1.0)
    assert np.array_equal(relaxed[0], raw[0]) and np.array_equal(relaxed[-1], raw[-1])

    def clear(p):
        return static_distance(grid.blocked, 1.0, grid.clearance, p[0], p[1], 2.0)[0]

    before = np.array([clear(p) for p in raw])
    after = np.array([clear(p) for p in relaxed])
    assert after.min() >= min(before.min(), 1.0) - 0.05
    assert np.mean(np.minimum(after, 1.0)) > np.mean(np.minimum(before, 1.0))


def test_relaxation_never_pushes_the_path_off_the_map():
    # a wall one cell in from the map's right edge, the path in the strip between them: the band's
    # push (away from the wall) points off the map, where the clamped field looked just as clear
    blocked = np.zeros((30, 10), bool)
    blocked[2:28, 8] = True
    grid = GridMap(blocked, 1.0)
    path = resample_polyline(np.array([[9.5, 0.5], [9.5, 29.5]]), 0.25)
    relaxed = relax_path(grid, path, 1.5)
    assert relaxed[:, 0].max() <= 10.0 and relaxed[:, 0].min() >= 0.0
    assert relaxed[:, 1].min() >= 0.0 and relaxed[:, 1].max() <= 30.0


def test_reset_before_step_is_required():
    with pytest.raises(ValueError, match="reset"):
        BJADWAPlanner(block_grid(), VEH).step(np.zeros(5))


def test_resample_polyline_spacing():
    pts = resample_polyline(np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 1.0]]), 0.25)
    assert np.hypot(*np.diff(pts, axis=0).T).max() <= 0.25 + 1e-12
    assert np.allclose(pts[-1], [3.0, 1.0])


def test_drives_round_a_corner_to_the_goal():
    grid = crossing_grid()
    res = drive(grid, [0.75, 10.0, 0.0], [6.5, 19.0], BJADWAPlanner(grid, VEH), max_time=60.0)
    assert res.success and res.collision == "none"
    assert res.states[:, 3].max() <= VEH.max_speed + 1e-12
    assert res.time_to_goal < 30.0


def test_classic_baseline_drives_on_out_of_a_corner_stall():
    """A* + classic DWA stalls at the corner of the raw A* path (a local minimum of its score: any
    forward rollout turns its heading away from the look-ahead point). The car has no reverse gear, so
    the shared recovery drives on along the admissible forward rollout that ends closest to the path
    and replans: it reaches the goal, without touching anything; with the recovery off it stays."""
    grid = crossing_grid()
    assert VEH.min_speed >= 0
    res = drive(grid, [0.75, 10.0, 0.0], [6.5, 19.0], BJADWAPlanner.classic(grid, VEH), max_time=60.0)
    assert res.success and res.collision == "none"
    off = BJADWAPlanner.classic(grid, VEH, forward_recovery=False)
    stuck = drive(grid, [0.75, 10.0, 0.0], [6.5, 19.0], off, max_time=60.0)
    assert not stuck.success and stuck.collision == "none"
    assert off.recovery.recoveries == 0


def test_stops_for_a_mover_on_the_path_then_proceeds():
    """A wide mover crosses the road on the car's path: the car comes (almost) to a stop before it,
    waits, and drives on to the goal once the mover has passed (the paper's oncoming-car behaviour)."""
    grid = crossing_grid()
    mover = patrol_discs([(6.5, 8.0, 6.5, 19.0)], [0.25], [0.6])
    res = drive(grid, [0.75, 10.0, 0.0], [19.0, 10.0], BJADWAPlanner(grid, VEH), mover, max_time=60.0)
    v = res.states[:, 3]
    moving = int(np.argmax(v > 0.5))
    slowest = moving + int(np.argmin(v[moving:]))
    assert v[slowest] < 0.1
    assert res.states[slowest, 0] < 6.5 - 0.6 - 0.35          # it waited before the mover's track
    assert res.success and res.collision == "none"
    gaps = np.hypot(*(res.states[:, :2] - res.mover_positions[:, 0]).T)
    assert gaps.min() > 0.6 + 0.2


def test_the_world_detects_a_collision_exactly():
    """A planner that never brakes drives straight into a disc standing on the road: the env's world
    reports a collision with a mover, the car moving, within one step of the first contact."""
    grid = crossing_grid()

    class Blind:
        vehicle = VEH
        dt = 0.1

        def reset(self, state, goal):
            pass

        def step(self, state, movers):
            from planners.fusion import FusionStep

            return FusionStep((1.0, 0.0), None, np.zeros(2), 0.0, 0.0)

    mover = patrol_discs([(5.0, 10.0, 5.0, 11.0)], [0.0], [0.3])
    res = drive(grid, [1.0, 10.0, 0.0], [19.0, 10.0], Blind(), mover, max_time=20.0)
    assert res.collision == "moving" and res.collision_ego_moving and not res.success
    front_at_hit = res.states[-1, 0] + 0.5 * VEH.length
    assert 5.0 - 0.3 <= front_at_hit <= 5.0 - 0.3 + VEH.max_speed * 0.1 + 1e-9
    assert res.states[-2, 0] + 0.5 * VEH.length < 5.0 - 0.3     # no contact one step earlier


def test_closed_loop_is_deterministic():
    """The same movers (random patrol lines of the env's placement, seed 0) and the same planner
    settings give the same episode bit for bit."""
    grid = block_grid()

    def run() -> Run:
        rng = np.random.default_rng(0)
        ends = [np.array([0.5, 0.5]), np.array([19.5, 19.5])]
        lines = patrol_lanes(grid, rng, 4, 0.3, (3.0, 8.0), ends, 1.5)
        speeds = rng.uniform(0.2, 0.4, len(lines)).tolist()
        return drive(grid, [0.5, 0.5, 0.0], [19.5, 19.5], BJADWAPlanner(grid, VEH),
                     patrol_discs(lines, speeds, [0.3] * len(lines)), max_time=40.0)

    a, b = run(), run()
    assert a.mover_positions.shape[1] == 4
    assert np.array_equal(a.states, b.states) and np.array_equal(a.mover_positions, b.mover_positions)
    assert a.success == b.success and a.collision == b.collision


def test_narrow_cells_marks_only_one_cell_passages():
    """A free cell is narrow when blocked cells or the map edge close it in on two opposite sides."""
    g = GridMap.from_ascii("......\n.##.#.\n......\n.####.", 1.0)
    n = narrow_cells(g.blocked)
    assert n[1, 3]                          # between two blocks, left and right
    assert n[1, 0] and n[1, 5]              # between a block and the map edge
    assert n[0, 1] and n[3, 0]              # the edge above / left, a block below / right
    assert not n[0, 0] and not n[2, 3] and not n[0, 3]     # open on a side of each pair
    assert not n[g.blocked].any()


def test_global_path_avoids_one_cell_passages_when_the_way_round_is_short():
    text = "............\n............\n....####....\n....####....\n............\n....####....\n" \
           "....####....\n....####...."
    g = GridMap.from_ascii(text, 1.0)
    narrow = narrow_cells(g.blocked)
    counts = {}
    for avoid in (True, False):
        p = BJADWAPlanner(g, VEH, config=FusionConfig(avoid_narrow=avoid))
        cells = g.world_to_cell(p.plan_reference(np.array([1.5, 3.5]), np.array([10.5, 3.5])))
        counts[avoid] = int(narrow[cells[:, 1], cells[:, 0]].sum())
    assert counts[True] == 0 < counts[False]


@pytest.mark.parametrize("min_speed", [-0.3, 0.0])
def test_dwa_reverse_samples_back_out_of_a_wall(min_speed):
    """Nose up to a wall with the goal beside it, too close to turn: a car with a reverse gear backs
    out through the DWA's own reverse samples (the recovery manoeuvre of the fusion is exercised in
    ``tests/test_recovery.py``) and reaches the goal; a car without one never reverses (and hits
    nothing)."""
    b = np.zeros((20, 20), bool)
    b[:, 18:] = True
    b[:8, 14:] = True
    g = GridMap(b, 0.5)
    veh = VehicleParams(min_speed=min_speed)
    planner = BJADWAPlanner(g, veh)
    res = drive(g, [6.4, 2.0, 0.0], [8.0, 8.0], planner, max_time=40.0)
    assert res.collision == "none"
    if min_speed < 0:
        assert res.success and res.states[:, 3].min() < -0.1
    else:
        assert res.states[:, 3].min() >= 0.0 and planner.recovery.recoveries == 0


def test_stuck_breaker_closes_the_way_ahead_and_takes_the_way_round():
    """Two ways from west to east round a block: stuck on the short one (a one-cell lane along the
    bottom), the planner's stuck breaker returns a path that avoids the next metres of it (over the
    top), or None when the way round is more than twice as long."""
    text = "..............\n..##########..\n..##########..\n..............\n.............."
    g = GridMap.from_ascii(text, 1.0)
    cfg = FusionConfig(relax_clearance=0.0, plan_inflation=0.0, avoid_narrow=False)
    planner = BJADWAPlanner(g, VEH, config=cfg)
    state = np.array([0.5, 0.5, 0.0, 0.0, 0.0])
    planner.reset(state, np.array([13.5, 0.5]))
    assert planner.reference_path[:, 1].max() < 1.0          # the short way: along the bottom lane
    around = planner.recovery.around_stuck(state)
    assert around is not None and around[:, 1].max() > 3.0   # over the top of the block
    assert around[(around[:, 0] > 1.2) & (around[:, 0] < 3.2), 1].min() > 1.0   # never in the closed cells
    assert np.allclose(around[-1], [13.5, 0.5])
    long_way = "..............\n.############.\n.############.\n..............\n.............."
    planner = BJADWAPlanner(GridMap.from_ascii(long_way, 1.0), VEH, config=cfg)
    state = np.array([0.5, 0.5, 0.0, 0.0, 0.0])
    planner.reset(state, np.array([2.5, 0.5]))
    assert planner.recovery.around_stuck(state) is None               # round the top: > 2x as long


def test_makes_room_for_a_yielding_mover_standing_head_on():
    """A disc that yields to the car stands head-on in a 3 m corridor, waiting for the car on its
    patrol line down the middle: the planner's way out keeps off the whole patrol line (along a side
    lane); nothing changes for a disc that does not yield or has the car out of its way, and there is
    no way out in a one-lane corridor."""
    from planners.obstacles import MovingObstacles

    g = GridMap.from_ascii("............\n............\n............", 1.0)
    cfg = FusionConfig(relax_clearance=0.0, plan_inflation=0.0, avoid_narrow=False)
    planner = BJADWAPlanner(g, VEH, config=cfg)
    state = np.array([1.5, 1.5, 0.0, 0.0, 0.0])
    planner.reset(state, np.array([10.5, 1.5]))

    def disc(yields: bool, heading: float = np.pi, y: float = 1.5) -> MovingObstacles:
        return MovingObstacles([[2.6, y]], [[0.0, 0.0]], [0.3], headings=[heading],
                               patrol_ends=[[2.0, y, 10.0, y]], yields=[yields])

    around = planner.recovery.around_patrol(state, disc(True))
    assert around is not None and np.allclose(around[-1], [10.5, 1.5])
    inner = around[(around[:, 0] > 2.6) & (around[:, 0] < 9.4)]
    assert len(inner) and np.all(np.abs(inner[:, 1] - 1.5) > 0.6)     # off the patrol line
    assert planner.recovery.around_patrol(state, disc(False)) is None            # drives on: no standoff
    assert planner.recovery.around_patrol(state, disc(True, heading=0.0)) is None   # the car is behind it
    lane = BJADWAPlanner(GridMap.from_ascii("............", 1.0), VEH, config=cfg)
    state = np.array([1.5, 0.5, 0.0, 0.0, 0.0])
    lane.reset(state, np.array([10.5, 0.5]))
    assert lane.recovery.around_patrol(state, disc(True, y=0.5)) is None         # one lane: no way round
