"""Every replan trigger and every recovery of ``BJADWAPlanner`` fires through its public ``step()``.

Scripted closed loops (the planner's command → the bicycle model, the same function the env steps
the ego with) put the car where each mechanism of :mod:`planners.fusion` is needed, and each test
asserts that it fired (``FusionStep.replanned``, the planner's counters) and that the car then
reaches the goal without touching anything. The last tests do the same through the env and
``ExpertPolicy`` on scenario episodes in which the mechanism is needed.

Collisions are checked independently of the planner's own geometry: points sampled over the car's
rectangle against the grid's blocked cells, and the exact rectangle-to-disc distance to each mover.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pytest

import bjadwa_env  # noqa: F401
from agents import ExpertPolicy
from agents.evaluation import run_episode
from planners import BJADWAPlanner, FusionConfig, GridMap, MovingObstacles, VehicleParams
from planners.fusion import FusionStep
from planners.prediction import yielding_in_way
from planners.vehicle import step_state

OPEN = GridMap(np.zeros((40, 48), bool), 0.5)           # 24 m x 20 m, nothing in it
START, GOAL = np.array([2.0, 10.0, 0.0, 0.0, 0.0]), np.array([22.0, 10.0])


def touches(grid: GridMap, state: np.ndarray, veh: VehicleParams, movers: MovingObstacles | None) -> bool:
    """The car's rectangle overlaps a blocked cell (or leaves the map) or a mover's disc."""
    x, y, phi = state[:3]
    c, s = np.cos(phi), np.sin(phi)
    hl, hw = 0.5 * veh.length, 0.5 * veh.width
    u, v = np.meshgrid(np.linspace(-hl, hl, 15), np.linspace(-hw, hw, 7))
    px, py = x + c * u - s * v, y + s * u + c * v
    cx, cy = np.floor(px / grid.resolution).astype(int), np.floor(py / grid.resolution).astype(int)
    if cx.min() < 0 or cy.min() < 0 or cx.max() >= grid.width or cy.max() >= grid.height:
        return True
    if grid.blocked[cy, cx].any():
        return True
    if movers is not None:
        for p, r in zip(movers.positions, movers.radii, strict=True):
            dx, dy = p[0] - x, p[1] - y
            lu, lv = c * dx + s * dy, -s * dx + c * dy            # the disc's centre in the car's frame
            if np.hypot(lu - np.clip(lu, -hl, hl), lv - np.clip(lv, -hw, hw)) <= r:
                return True
    return False


def drive(planner: BJADWAPlanner, start: np.ndarray, goal: np.ndarray,
          movers: Callable[[int, np.ndarray], MovingObstacles | None] | None = None, steps: int = 900,
          kick: Callable[[int, np.ndarray], None] | None = None) -> tuple[list[FusionStep], np.ndarray]:
    """Run the planner in the loop from ``start`` (planned without movers: they appear in ``step``);
    ``movers(k, state)`` gives the movers at step ``k``, ``kick(k, state)`` may push the car. Stops
    at the goal; fails the test on any contact."""
    state = np.array(start, dtype=np.float64)
    planner.reset(state, goal)
    limits = planner.vehicle.as_array()
    log: list[FusionStep] = []
    states = [state.copy()]
    for k in range(steps):
        mv = movers(k, state) if movers is not None else None
        if kick is not None:
            kick(k, state)
        fs = planner.step(state, mv)
        log.append(fs)
        if fs.done:
            break
        step_state(state, fs.command[0], fs.command[1], limits, planner.dt, state)
        states.append(state.copy())
        assert not touches(planner.grid, state, planner.vehicle, mv), f"contact at step {k}: {state}"
    return log, np.array(states)


def reasons(log: list[FusionStep]) -> list[tuple[int, str]]:
    return [(k, f.replanned) for k, f in enumerate(log) if f.replanned]


def test_deviation_replan_when_the_car_is_pushed_off_its_path():
    """Pushed 1.5 m sideways (more than ``replan_deviation``), the planner replans from where the car
    is, on that very step and for that reason only, and drives on to the goal."""
    planner = BJADWAPlanner(OPEN, VehicleParams())
    pushed = []

    def kick(k, state):
        if k == 30:
            state[1] += 1.5
            pushed.append(state[:2].copy())

    log, _ = drive(planner, START, GOAL, kick=kick)
    assert reasons(log) == [(30, "deviation")] and planner.replans == 1
    assert np.allclose(planner.reference_path[0], pushed[0])       # planned afresh from the car
    assert log[30].deviation < planner.config.replan_deviation     # and tracked from there
    assert log[-1].done


def test_conflict_replan_takes_a_path_round_a_mover_that_appears_on_it():
    """A standing mover appears on the path ahead (gap acceptance: the path is contested): the
    planner replans round its sweep on that step, and the car passes it to the goal."""
    planner = BJADWAPlanner(OPEN, VehicleParams())
    mover = MovingObstacles([[14.0, 10.0]], [[0.0, 0.0]], [0.6])
    log, states = drive(planner, START, GOAL, lambda k, s: None if k < 30 else mover)
    assert reasons(log) == [(30, "conflict")]
    clear = 0.6 + 0.5 * planner.vehicle.width
    assert np.hypot(*(planner.reference_path - mover.positions[0]).T).min() > clear
    assert log[-1].done and states[:, 0].max() > 16.0


def test_reverse_recovery_then_the_stuck_breaker_get_round_an_unmapped_obstacle():
    """A disc the global plan does not know of stands on the path (no gap acceptance, no blocked
    replan): the car stalls before it, backs up (a real reverse manoeuvre, ``recovery``), replans,
    stalls at the same place again — and the stuck breaker closes the stretch ahead, so the next
    path goes round the disc and the car reaches the goal."""
    veh = VehicleParams(min_speed=-0.3)
    cfg = FusionConfig(conflict_check=False, blocked_timeout=1e3)
    planner = BJADWAPlanner(OPEN, veh, config=cfg)
    disc = MovingObstacles([[12.0, 10.0]], [[0.0, 0.0]], [0.3])
    log, states = drive(planner, START, GOAL, lambda k, s: disc)
    assert log[-1].done
    assert planner.recovery.recoveries >= 2 and planner.recovery.stuck_breaks >= 1
    assert [r for _, r in reasons(log)] == ["recovery"] * planner.recovery.recoveries
    assert states[:, 3].min() < -0.1                       # it did drive backwards
    assert np.hypot(*(planner.reference_path - disc.positions[0]).T).min() > 0.3 + 0.5 * veh.width
    # the same car without the breaker backs up and replans too, but never closes a stretch
    plain = BJADWAPlanner(OPEN, veh, config=FusionConfig(conflict_check=False, blocked_timeout=1e3,
                                                         stuck_recoveries=0))
    drive(plain, START, GOAL, lambda k, s: disc, steps=450)
    assert plain.recovery.recoveries >= 2 and plain.recovery.stuck_breaks == 0


def test_no_recovery_without_a_reverse_gear():
    """The same stall for a car that cannot reverse: no recovery manoeuvre starts, it never
    commands a reverse speed (and touches nothing)."""
    planner = BJADWAPlanner(OPEN, VehicleParams(min_speed=0.0),
                            config=FusionConfig(conflict_check=False, blocked_timeout=1e3))
    disc = MovingObstacles([[12.0, 10.0]], [[0.0, 0.0]], [0.3])
    log, states = drive(planner, START, GOAL, lambda k, s: disc, steps=400)
    assert planner.recovery.recoveries == 0 and planner.recovery.reversing == 0.0
    assert min(f.command[0] for f in log) >= 0.0 and states[:, 3].min() >= 0.0


class YieldingPatrol:
    """A disc patrolling the middle line of a corridor that yields to the car: it stands while the
    car is in its way within 1.5 m ahead (the env's rule, :func:`planners.prediction.yielding_in_way`),
    else drives on, turning back at the ends of its line."""

    ends = np.array([3.0, 1.5, 16.0, 1.5])

    def __init__(self) -> None:
        self.pos = np.array([12.0, 1.5])
        self.dir = -1.0
        self.stood = 0

    def snapshot(self, vel: np.ndarray) -> MovingObstacles:
        head = 0.0 if self.dir > 0 else np.pi
        return MovingObstacles([self.pos.copy()], [vel], [0.3], headings=[head], patrol_ends=[self.ends],
                               yields=[True])

    def __call__(self, k: int, state: np.ndarray) -> MovingObstacles:
        in_way, along, _ = yielding_in_way(self.snapshot(np.array([0.4 * self.dir, 0.0])), state, (0.35, 0.2))
        if in_way[0] and along[0] < 1.5:
            self.stood += 1
            return self.snapshot(np.zeros(2))
        vel = np.array([0.4 * self.dir, 0.0])
        self.pos = self.pos + 0.1 * vel
        if not self.ends[0] < self.pos[0] < self.ends[2]:
            self.dir = -self.dir
        return self.snapshot(vel)


def test_yield_room_makes_way_for_a_yielding_mover_standing_head_on():
    """Head-on in a 3 m corridor with a disc that yields to the car: each waits for the other. The
    car backs up and the replan after it keeps off the disc's whole patrol line (``yield_room``), so
    the car passes beside the disc and reaches the goal."""
    corridor = GridMap(np.zeros((6, 44), bool), 0.5)
    planner = BJADWAPlanner(corridor, VehicleParams(min_speed=-0.3))
    patrol = YieldingPatrol()
    log, states = drive(planner, np.array([1.0, 1.5, 0.0, 0.0, 0.0]), np.array([20.5, 1.5]), patrol)
    assert patrol.stood > 10                              # the standoff happened
    assert planner.recovery.recoveries >= 1 and planner.recovery.yield_rooms >= 1
    assert "recovery" in [r for _, r in reasons(log)]
    assert log[-1].done
    # the car passed the stretch of the patrol line beside it, not on it
    beside = states[(states[:, 0] > 4.0) & (states[:, 0] < 15.0)]
    assert len(beside) and np.abs(beside[:, 1] - 1.5).max() > 0.5


def _expert_episode(env_id: str, seed: int, **fusion):
    """One episode of the expert through the env, with every FusionStep's replan reason."""
    env = gym.make(env_id)
    policy = ExpertPolicy(env, fusion=fusion or None)
    seen: list[str] = []
    predict = policy.predict

    def recording(obs, state=None, episode_start=None, deterministic=True):
        out = predict(obs, state, episode_start, deterministic)
        seen.append(policy.last_steps[0].replanned)
        return out

    policy.predict = recording                            # type: ignore[method-assign]
    row, _ = run_episode(env, policy, seed)
    env.close()
    return row, [r for r in seen if r], policy._planners[0]


def test_blocked_replan_in_the_oncoming_scene():
    """Oncoming: the car waits behind a parked obstacle, held by the oncoming traffic, and after
    ``blocked_timeout`` s replans with the blocking movers marked; it then reaches the goal."""
    row, seen, _ = _expert_episode("bjadwa/Oncoming-v0", 2)
    assert "blocked" in seen
    assert row["success"] and row["collision"] == "none"


@pytest.mark.parametrize("seed, counter", [(6, "yield_rooms"), (30, "stuck_breaks")])
def test_recoveries_in_the_mixed_scene(seed, counter):
    """Mixed (Map 4, yielding discs, a reverse gear): episodes in which the car backs up and the
    replan after it makes room for a yielding disc (seed 6) or closes the stretch where it got stuck
    twice (seed 30); each reaches the goal."""
    row, seen, planner = _expert_episode("bjadwa/Mixed-v0", seed)
    assert planner.recovery.recoveries >= 1 and getattr(planner.recovery, counter) >= 1
    assert "recovery" in seen
    assert row["success"] and row["collision"] == "none"
