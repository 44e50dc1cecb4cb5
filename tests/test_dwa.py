"""The improved DWA (Eq. 9-13) and the classic DWA: window, admissibility, terms, fallbacks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planners import ClassicDWA, ImprovedDWA, MovingObstacles, VehicleParams
from planners.dwa import (
    ClassicDWAConfig,
    ImprovedDWAConfig,
    goal_direction_term,
    local_density,
    path_heading_term,
    safety_term,
    speed_term,
    static_distance,
)
from planners.geometry import box_corners, box_obstacle_distance, poly_point_distance
from planners.grid import GridMap
from planners.prediction import mover_discs, predict_discs, yield_stop_times

VEH = VehicleParams()


def open_grid(w: int = 40, h: int = 40, res: float = 0.5) -> GridMap:
    return GridMap(np.zeros((h, w), bool), res)


def random_scene(rng: np.random.Generator) -> tuple[GridMap, np.ndarray, MovingObstacles]:
    blocked = rng.random((30, 30)) < 0.12
    blocked[12:18, 12:18] = False
    grid = GridMap(blocked, 0.5)
    state = np.array([7.5, 7.5, rng.uniform(-np.pi, np.pi), rng.uniform(0, 1), rng.uniform(-0.3, 0.3)])
    m = 6
    pos = state[:2] + rng.uniform(-4, 4, (m, 2))
    vel = rng.uniform(-0.6, 0.6, (m, 2))
    return grid, state, MovingObstacles(pos, vel, np.full(m, 0.3))


def test_config_errors_name_the_key():
    with pytest.raises(ValueError, match="horizon"):
        ImprovedDWAConfig(horizon=-1.0)
    with pytest.raises(ValueError, match="alpha"):
        ImprovedDWAConfig(alpha=1.5)
    with pytest.raises(ValueError, match="n_speed"):
        ImprovedDWAConfig(n_speed=0)
    with pytest.raises(ValueError, match="clearance_cap"):
        ClassicDWAConfig(clearance_cap=0.0)
    with pytest.raises(ValueError, match="ImprovedDWAConfig"):
        ImprovedDWA(VEH, ClassicDWAConfig())


def test_defaults_meet_the_sampling_budget():
    cfg = ImprovedDWAConfig()
    assert cfg.n_speed * cfg.n_steer >= 11 * 21
    assert cfg.horizon >= 2.0 and cfg.dt <= 0.1


def test_window_respects_the_bicycle_limits():
    dwa = ImprovedDWA(VEH)
    state = np.array([0.0, 0.0, 0.0, 0.8, 0.5])
    cmd = dwa.window(state)
    assert cmd.shape == (dwa.n_samples, 2)
    win = cmd[:-1]
    tw = dwa.config.window_time
    assert win[:, 0].min() == pytest.approx(max(VEH.min_speed, 0.8 - VEH.max_accel * tw))
    assert win[:, 0].max() == pytest.approx(min(VEH.max_speed, 0.8 + VEH.max_accel * tw))
    assert win[:, 1].max() == pytest.approx(VEH.max_steer)
    assert win[:, 1].min() == pytest.approx(0.5 - VEH.max_steer_rate * tw)
    assert tuple(cmd[-1]) == (0.0, 0.5)           # the braking sample


@pytest.mark.parametrize("seed", range(12))
def test_never_picks_a_rollout_it_scored_as_colliding(seed):
    """The chosen rollout is admissible, has the best score, and an independent exact check (the
    car's rectangle against cells and the movers' predicted discs) finds it collision-free."""
    rng = np.random.default_rng(seed)
    grid, state, movers = random_scene(rng)
    dwa = ImprovedDWA(VEH)
    res = dwa.control(state, grid, state[:2] + [3.0, 0.0], None, movers)
    scores = np.where(res.admissible, res.scores, -np.inf)
    assert np.all(np.isneginf(res.scores[~res.admissible]))
    if res.best < 0:
        assert not res.admissible.any()
        return
    assert res.admissible[res.best]
    assert res.scores[res.best] == scores.max()
    hl, hw = 0.5 * VEH.length, 0.5 * VEH.width
    car = np.empty((4, 2))
    for k, s in enumerate(res.trajectories[res.best]):
        t = (k + 1) * dwa.config.dt
        assert box_obstacle_distance(grid.blocked, grid.resolution, s[0], s[1], s[2], hl, hw, 1.0) > 0.0
        box_corners(s[0], s[1], s[2], hl, hw, car)
        for p, v, r in zip(movers.positions, movers.velocities, movers.radii, strict=True):
            q = p + v * t
            assert poly_point_distance(car, q[0], q[1]) > r


def test_static_distance_is_exact_near_and_a_lower_bound_far():
    rng = np.random.default_rng(3)
    blocked = rng.random((20, 20)) < 0.15
    grid = GridMap(blocked, 0.5)
    cells = np.argwhere(blocked)
    near = 0.8
    for _ in range(300):
        p = rng.uniform(0.0, 10.0, 2)
        if grid.blocked[int(p[1] / 0.5), int(p[0] / 0.5)]:
            continue
        lo = cells * 0.5
        dx = np.maximum.reduce([lo[:, 1] - p[0], np.zeros(len(lo)), p[0] - lo[:, 1] - 0.5])
        dy = np.maximum.reduce([lo[:, 0] - p[1], np.zeros(len(lo)), p[1] - lo[:, 0] - 0.5])
        true = min(np.hypot(dx, dy).min(), p[0], p[1], 10.0 - p[0], 10.0 - p[1])
        value, lower = static_distance(grid.blocked, 0.5, grid.clearance, p[0], p[1], near)
        assert lower <= true + 1e-9
        if true <= near:
            assert value == pytest.approx(true, abs=1e-9)


def test_straight_road_full_speed_and_terms():
    """In the open, aligned with the path: full speed, no steering, A = θ = 1, V = 1 (Eq. 9-11)."""
    grid = open_grid()
    dwa = ImprovedDWA(VEH)
    state = np.array([3.0, 10.0, 0.0, VEH.max_speed, 0.0])
    path = np.array([[3.0, 10.0], [18.0, 10.0]])
    res = dwa.control(state, grid, path[-1], path)
    assert res.command == pytest.approx((VEH.max_speed, 0.0))
    a, s, v, th = res.terms[res.best]
    assert a == pytest.approx(1.0) and th == pytest.approx(1.0) and v == pytest.approx(1.0)
    assert 0.99 < s <= 1.0


def test_safety_term_falls_near_obstacles():
    """Eq. 12 read as its text says: S = 1 - exp(-d²/2σ²) is lower for a rollout closer to a wall."""
    blocked = np.zeros((40, 40), bool)
    blocked[24:, :] = True                         # wall below y = 12
    grid = GridMap(blocked, 0.5)
    dwa = ImprovedDWA(VEH)
    state = np.array([3.0, 10.0, 0.0, 0.5, 0.0])
    res = dwa.control(state, grid, np.array([15.0, 10.0]))
    ok = res.admissible[:-1]
    toward = res.commands[:-1, 1] > 0.2            # turning towards +y, the wall
    away = res.commands[:-1, 1] < -0.2
    assert res.terms[:-1][ok & toward, 1].mean() < res.terms[:-1][ok & away, 1].mean()


def test_cost_terms_are_the_papers_formulas():
    """The compiled terms V, θ, A, S (Eq. 9-12) at the points where their formulas are known, and the
    terms of a scored rollout equal them evaluated on its end pose."""
    vmax = VEH.max_speed
    assert speed_term(vmax, vmax) == pytest.approx(1.0) and speed_term(0.0, vmax) == 0.0
    assert speed_term(0.5 * vmax, vmax) == pytest.approx(math.tanh(0.5) / math.tanh(1.0))
    assert path_heading_term(0.3, 0.3, 1.0) == 1.0 and path_heading_term(1.5, 0.0, 1.0) == 0.0
    assert path_heading_term(0.25, 0.0, 1.0) == pytest.approx(0.75)
    assert goal_direction_term(0.0, math.pi) == pytest.approx(0.0)
    assert goal_direction_term(3.0, -3.0) == pytest.approx(1.0 - (2 * math.pi - 6.0) / math.pi)  # wrapped
    assert safety_term(0.0, 0.3) == 0.0 and safety_term(-0.1, 0.3) == 0.0
    assert safety_term(0.3, 0.3) == pytest.approx(1.0 - math.exp(-0.5))
    grid = open_grid()
    dwa = ImprovedDWA(VEH)
    state = np.array([3.0, 10.0, 0.1, 0.5, 0.0])
    path = np.array([[3.0, 10.0], [18.0, 10.0]])
    res = dwa.control(state, grid, path[-1], path)
    k = res.best
    end = res.trajectories[k, -1]
    goal_x = 3.0 + max(end[0] - 3.0, 0.0) + dwa.config.lookahead          # Eq. 11's local goal
    a, s, v, th = res.terms[k]
    assert a == pytest.approx(goal_direction_term(end[2], math.atan2(10.0 - end[1], goal_x - end[0])))
    assert th == pytest.approx(path_heading_term(end[2], 0.0, dwa.config.theta_max))
    assert v == pytest.approx(speed_term(res.trajectories[k, :, 3].mean(), vmax))
    assert s == pytest.approx(safety_term(res.clearance[k], dwa.config.sigma_s))
    assert res.scores[k] == pytest.approx(res.weights @ res.terms[k])          # Eq. 13


def test_density_shifts_weight_from_speed_to_safety():
    cfg = ImprovedDWAConfig()
    w0, w1 = cfg.effective_weights(0.0), cfg.effective_weights(1.0)
    assert w1[1] > w0[1] and w1[2] < w0[2]
    assert w1[0] == w0[0] and w1[3] == w0[3]
    open_map = open_grid()
    none = np.empty((0, 2))
    assert local_density(open_map.blocked, 0.5, 10.0, 10.0, 2.0, none, np.empty(0)) == 0.0
    dense = GridMap(np.ones((40, 40), bool), 0.5)
    assert local_density(dense.blocked, 0.5, 10.0, 10.0, 2.0, none, np.empty(0)) == 1.0


def test_brakes_when_nothing_is_admissible():
    blocked = np.zeros((40, 40), bool)
    blocked[:, 13:] = True          # wall 0.15 m ahead of the front: shorter than the braking distance
    grid = GridMap(blocked, 0.5)
    dwa = ImprovedDWA(VEH)
    state = np.array([6.0, 10.0, 0.0, VEH.max_speed, 0.0])
    res = dwa.control(state, grid, np.array([15.0, 10.0]))
    assert res.best == -1 and res.braking and not res.admissible.any()
    assert res.chosen == dwa.n_samples - 1 and res.command == (0.0, 0.0)


def test_evades_a_mover_that_would_hit_the_braking_car():
    grid = open_grid()
    dwa = ImprovedDWA(VEH)
    state = np.array([8.0, 10.0, 0.0, 0.0, 0.0])
    movers = MovingObstacles([[5.0, 10.0]], [[0.5, 0.0]], [0.3])     # coming from behind
    res = dwa.control(state, grid, np.array([18.0, 10.0]), None, movers)
    assert res.command[0] > 0.0


def test_moving_obstacles_are_predicted_at_the_same_instants():
    """A mover crossing 1.5 m ahead blocks the full-speed rollouts that would meet it there; frozen
    at its current position (the classic DWA's view) it blocks nothing straight ahead."""
    grid = open_grid()
    state = np.array([5.0, 10.0, 0.0, 1.0, 0.0])
    movers = MovingObstacles([[6.5, 8.5]], [[0.0, 1.0]], [0.3])      # at (6.5, 10) in 1.5 s
    improved = ImprovedDWA(VEH).control(state, grid, np.array([15.0, 10.0]), None, movers)
    straight_fast = (np.abs(improved.commands[:, 1]) < 1e-9) & (improved.commands[:, 0] > 0.9)
    assert not improved.admissible[straight_fast].any()
    classic = ClassicDWA(VEH).control(state, grid, np.array([15.0, 10.0]), None, movers)
    assert classic.admissible[straight_fast].all()


def test_classic_dwa_can_ignore_movers():
    grid = open_grid()
    state = np.array([5.0, 10.0, 0.0, 0.0, 0.0])
    movers = MovingObstacles([[5.9, 10.0]], [[0.0, 0.0]], [0.3])
    seen = ClassicDWA(VEH).control(state, grid, np.array([15.0, 10.0]), None, movers)
    blind = ClassicDWA(VEH, ClassicDWAConfig(movers_as_static=False)).control(
        state, grid, np.array([15.0, 10.0]), None, movers)
    assert blind.admissible.sum() > seen.admissible.sum()


def test_stop_line_is_respected():
    grid = open_grid()
    dwa = ImprovedDWA(VEH)
    state = np.array([3.0, 10.0, 0.0, 0.5, 0.0])
    path = np.array([[3.0, 10.0], [18.0, 10.0]])
    res = dwa.control(state, grid, path[-1], path, stop_at=1.5)
    assert res.best >= 0
    assert res.trajectories[res.best, -1, 0] <= 3.0 + 1.5 + 1e-9


def test_mover_footprints_are_covered_by_discs():
    movers = MovingObstacles([[0.0, 0.0]], [[1.0, 0.0]], [0.4], headings=[0.3], half_extents=[[0.35, 0.2]])
    pos, vel, rad = mover_discs(movers)
    assert len(pos) >= 2 and np.all(vel == [1.0, 0.0])
    c, s = math.cos(0.3), math.sin(0.3)
    for lx in np.linspace(-0.35, 0.35, 8):          # every point of the rectangle is in some disc
        for ly in np.linspace(-0.2, 0.2, 5):
            p = np.array([lx * c - ly * s, lx * s + ly * c])
            assert np.min(np.hypot(*(pos - p).T) - rad) <= 1e-9


def test_bad_state_is_an_error():
    with pytest.raises(ValueError, match="finite"):
        ImprovedDWA(VEH).control(np.array([np.nan, 0, 0, 0, 0]), open_grid(), np.zeros(2))


def test_patrolling_movers_are_predicted_to_turn_back_at_the_line_ends():
    """A box mover patrolling (0, 0)-(2, 0) at 1 m/s, centre at 1.5: its centre is folded back into
    the line (reflection) and its discs follow the reversed heading; without a line it runs on."""
    line = MovingObstacles([[1.5, 0.0]], [[1.0, 0.0]], [0.45], [0.0], [[0.4, 0.2]], [[0.0, 0.0, 2.0, 0.0]])
    free = MovingObstacles([[1.5, 0.0]], [[1.0, 0.0]], [0.45], [0.0], [[0.4, 0.2]])
    assert np.all(np.isnan(free.patrol_ends))
    times = np.array([0.5, 1.0, 2.0, 3.0])
    pos, vel, _ = mover_discs(line)
    pred = predict_discs(line, pos, vel, times)
    centre = pred.mean(axis=1)
    np.testing.assert_allclose(centre[:, 0], [2.0, 1.5, 0.5, 0.5], atol=1e-12)
    front = np.argmax(pos[:, 0])                         # the front disc leads again after turning
    assert pred[1, front, 0] < centre[1, 0] < pred[0, front, 0]
    assert pred[3, front, 0] > centre[3, 0]
    np.testing.assert_allclose(predict_discs(free, pos, vel, times),
                               pos[None] + vel[None] * times[:, None, None])


def test_dwa_does_not_take_a_gap_a_patrol_mover_turns_back_into():
    """The car waits 1.6 m behind a mover's patrol line end; the mover drives away from it and would
    leave the car's path under constant velocity, but turns back at the end of its line. Knowing the
    line, the full-speed straight rollouts that would meet it on its way back are inadmissible."""
    grid = open_grid()
    state = np.array([5.0, 10.0, 0.0, 1.0, 0.0])
    pos, vel = [[7.6, 10.0]], [[0.6, 0.0]]
    blind = MovingObstacles(pos, vel, [0.3])
    aware = MovingObstacles(pos, vel, [0.3], patrol_ends=[[7.0, 10.0, 8.0, 10.0]])
    dwa = ImprovedDWA(VEH)
    res_blind = dwa.control(state, grid, np.array([15.0, 10.0]), None, blind)
    straight_fast = (np.abs(res_blind.commands[:, 1]) < 1e-9) & (res_blind.commands[:, 0] > 0.9)
    res_aware = dwa.control(state, grid, np.array([15.0, 10.0]), None, aware)
    assert res_blind.admissible[straight_fast].sum() > res_aware.admissible[straight_fast].sum()


def test_yielding_movers_are_predicted_to_stop_before_the_car():
    """A disc yielding to the car, 3 m ahead of it and coming head-on at 0.5 m/s, is predicted to
    stand ``yield_gap`` before the car's front; one that passes beside the car, or does not yield,
    runs on; a patrolling one whose line ends before that point turns back instead."""
    state = np.array([10.0, 10.0, 0.0, 0.0, 0.0])
    half = (0.5 * VEH.length, 0.5 * VEH.width)
    head_on = MovingObstacles([[13.0, 10.0], [13.0, 11.5]], [[-0.5, 0.0], [-0.5, 0.0]], [0.3, 0.3],
                              yields=[True, True])
    stops = yield_stop_times(head_on, state, half, 0.3)
    travel = 3.0 - 0.3 - half[0] - 0.3        # centre gap - its radius - the car's half length - gap
    np.testing.assert_allclose(stops, [travel / 0.5, np.inf])
    pos, vel, _ = mover_discs(head_on)
    pred = predict_discs(head_on, pos, vel, np.array([1.0, 5.0, 10.0]), stops)
    np.testing.assert_allclose(pred[:, 0, 0], [12.5, 13.0 - travel, 13.0 - travel])
    np.testing.assert_allclose(pred[:, 1, 0], [12.5, 10.5, 8.0])
    rude = MovingObstacles([[13.0, 10.0]], [[-0.5, 0.0]], [0.3])
    assert np.isinf(yield_stop_times(rude, state, half, 0.3)).all()
    turning = MovingObstacles([[13.0, 10.0]], [[-0.5, 0.0]], [0.3], patrol_ends=[[12.5, 10.0, 16.0, 10.0]],
                              yields=[True])
    assert np.isinf(yield_stop_times(turning, state, half, 0.3)).all()


def test_the_car_waits_for_a_yielding_mover_instead_of_fleeing():
    """A disc comes head-on at the standing car: one that drives on leaves nothing admissible (it
    would hit the car wherever it rests) and the car evades backwards at full reverse speed; one that
    yields stops in front of the car, so resting there is admissible and nothing needs to flee."""
    grid = open_grid()
    dwa = ImprovedDWA(VehicleParams(min_speed=-0.3), ImprovedDWAConfig(rest_horizon=3.0))
    state = np.array([8.0, 10.0, 0.0, 0.0, 0.0])
    kw = {"positions": [[9.6, 10.0]], "velocities": [[-0.5, 0.0]], "radii": [0.3]}
    rude = dwa.control(state, grid, np.array([18.0, 10.0]), None, MovingObstacles(**kw))
    assert rude.best == -1 and rude.command[0] < 0.0
    polite = dwa.control(state, grid, np.array([18.0, 10.0]), None, MovingObstacles(**kw, yields=[True]))
    assert polite.best >= 0 and polite.admissible[-1]
    assert polite.command[0] > rude.command[0]


def test_a_car_beside_a_disc_standing_for_it_is_not_frozen():
    """The car stands 0.11 m from a standing disc — inside the margin kept from movers (0.1 m + its
    growth), outside the static one (0.05 m). A disc that drives on may start any time: nothing is
    admissible. A disc that yields and has the car in its way stays put: the static margin applies,
    so the car may stand or back away."""
    grid = open_grid()
    dwa = ImprovedDWA(VehicleParams(min_speed=-0.3))
    state = np.array([8.0, 10.0, 0.0, 0.0, 0.0])
    kw = {"positions": [[8.85, 10.0]], "velocities": [[0.0, 0.0]], "radii": [0.3], "headings": [np.pi]}
    rude = dwa.control(state, grid, np.array([18.0, 10.0]), None, MovingObstacles(**kw))
    assert rude.best == -1 and not rude.admissible.any()
    polite = dwa.control(state, grid, np.array([18.0, 10.0]), None, MovingObstacles(**kw, yields=[True]))
    assert polite.best >= 0 and polite.admissible[-1]
    assert np.all(polite.clearance[polite.admissible] >= 0.05 - 1e-9)
