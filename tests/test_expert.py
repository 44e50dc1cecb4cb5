"""ExpertPolicy / ClassicPolicy in the env: SB3-style predict, action space, vector envs, goals."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import bjadwa_env
from agents import ClassicPolicy, ExpertPolicy, evaluate
from agents.evaluation import run_episode

#: Goals reached, k of n: episodes ``reset(seed=GOAL_SEED + i)`` — seeds used for no tuning, no
#: selection and no benchmark — of which at least k must reach the goal. n and k were fixed from
#: the policies' success rates over the 200 benchmark seeds (``benchmarks/results/evaluation.json``)
#: before these seeds were run, so that a policy with its benchmarked rate fails a test with a
#: probability below 1 %: the expert (rates 0.98-1.0) 3 of 4; the classic baseline 2 of 6 on
#: Oncoming (rate 0.75) and 2 of 8 on Crossing (0.61).
GOAL_SEED = 70_000
EXPERT_K_OF_N = (3, 4)
CLASSIC_K_OF_N = {"bjadwa/Oncoming-v0": (2, 6), "bjadwa/Crossing-v0": (2, 8)}


def _episodes(policy_cls, env_id: str, n: int) -> list[dict]:
    env = gym.make(env_id)
    policy = policy_cls(env)
    rows = [run_episode(env, policy, GOAL_SEED + i)[0] for i in range(n)]
    env.close()
    return rows


@pytest.mark.parametrize("env_id", bjadwa_env.ENV_IDS)
def test_expert_reaches_goals_k_of_n(env_id):
    """Every registered scenario: the expert reaches the goal in at least 3 of 4 unseen episodes and
    is never at fault in a collision (GridMap's movers do not yield: one may run into the car while
    it stands, which is no at-fault collision; the road scenes and Mixed see no collision at all)."""
    k, n = EXPERT_K_OF_N
    rows = _episodes(ExpertPolicy, env_id, n)
    assert sum(r["success"] for r in rows) >= k, rows
    assert not any(r["at_fault"] for r in rows), rows
    if env_id != "bjadwa/GridMap-v0":
        assert all(r["collision"] == "none" for r in rows), rows


@pytest.mark.parametrize("env_id", sorted(CLASSIC_K_OF_N))
def test_classic_baseline_reaches_goals_k_of_n(env_id):
    """The paper's A* + classic DWA baseline reaches goals too (where it can drive the scene): at
    least k of n unseen episodes end at the goal."""
    k, n = CLASSIC_K_OF_N[env_id]
    rows = _episodes(ClassicPolicy, env_id, n)
    assert sum(r["success"] for r in rows) >= k, rows


def test_predict_is_stable_baselines3_shaped():
    env = gym.make("bjadwa/Crossing-v0")
    obs, _ = env.reset(seed=2)
    policy = ExpertPolicy(env)
    action, state = policy.predict(obs, state=None, episode_start=np.array([True]), deterministic=True)
    assert state is None
    assert action.shape == env.action_space.shape and action.dtype == np.float32
    assert env.action_space.contains(action)
    # the action commands what the planner chose, through the env's own mapping
    v, delta = env.unwrapped.action_to_command(action)
    cmd = policy.last_steps[0].command
    assert v == pytest.approx(cmd[0], abs=1e-5) and delta == pytest.approx(cmd[1], abs=1e-5)
    env.close()


def test_classic_policy_drives():
    env = gym.make("bjadwa/Crossing-v0")
    obs, _ = env.reset(seed=0)
    policy = ClassicPolicy(env)
    speeds = []
    for _ in range(30):
        obs, _, term, trunc, info = env.step(policy.predict(obs)[0])
        speeds.append(env.unwrapped.ego_state[3])
        if term or trunc:
            break
    assert max(speeds) > 0.3
    env.close()


@pytest.mark.parametrize("env_id", ["bjadwa/Mixed-v0", "bjadwa/GridMap-v0"])
def test_classic_reaches_the_goal_on_the_static_scenes(env_id):
    """With no movers the A* + classic DWA baseline drives the map: at least 4 of 5 episodes reach
    the goal, none collides. Seeds 20000-20004: used neither for tuning (10000-10119) nor in the
    report (0-199)."""
    rep = evaluate("classic", env_id, n_episodes=5, seed=20000, config={"movers": 0}, keep_traces=0)
    assert sum(r["success"] for r in rep.rows) >= 4
    assert all(r["collision"] == "none" for r in rep.rows)


def test_sync_vector_env_gets_one_planner_per_sub_env():
    envs = gym.make_vec("bjadwa/Crossing-v0", num_envs=2, vectorization_mode="sync")
    obs, _ = envs.reset(seed=[3, 4])
    policy = ExpertPolicy(envs)
    for _ in range(5):
        actions, _ = policy.predict(obs)
        assert actions.shape == (2, 2)
        assert envs.action_space.contains(actions)
        obs, *_ = envs.step(actions)
    planners = policy._planners
    assert planners[0] is not planners[1]
    assert planners[0].grid is envs.envs[0].unwrapped.grid
    envs.close()


def test_async_vector_env_is_a_clear_error():
    class FakeAsync:
        num_envs = 2

    with pytest.raises(ValueError, match="other processes"):
        ExpertPolicy(FakeAsync())


def test_not_a_bjadwa_env_is_a_clear_error():
    env = gym.make("CartPole-v1")
    with pytest.raises(ValueError, match="not a bjadwa env"):
        ExpertPolicy(env)
    env.close()


def test_new_episode_is_detected_without_episode_start():
    env = gym.make("bjadwa/Oncoming-v0")
    obs, _ = env.reset(seed=0)
    policy = ExpertPolicy(env)
    policy.predict(obs)
    first = policy._planners[0].reference_path.copy()
    obs, _ = env.reset(seed=5)                       # another layout: a new grid object
    policy.predict(obs)
    assert not np.array_equal(first, policy._planners[0].reference_path)
    env.close()


def test_mixed_movers_yield_and_the_car_can_reverse():
    """Mixed's scenario defaults (see MixedEnv's docstring): movers yield to the ego, the car has a
    reverse gear; the other scenes keep non-yielding traffic and no reverse."""
    mixed = gym.make("bjadwa/Mixed-v0").unwrapped.config
    assert mixed.traffic.yield_to_ego and mixed.vehicle.min_speed < 0
    crossing = gym.make("bjadwa/Crossing-v0").unwrapped.config
    assert not crossing.traffic.yield_to_ego and crossing.vehicle.min_speed == 0


def test_expert_backs_out_when_wedged_on_map4():
    """Mixed seed 6 with the elastic band at 1 m (the preset's 1.5 m avoids this): the car ends up
    wedged at the corner of a block near (16, 6) with every forward rollout touching it; the
    recovery (reverse, replan) gets it to G."""
    env = gym.make("bjadwa/Mixed-v0")
    policy = ExpertPolicy(env, fusion={"relax_clearance": 1.0})
    row, _ = run_episode(env, policy, 6)
    planner = policy._planners[0]
    assert row["collision"] == "none"
    assert row["success"] and planner.recovery.recoveries >= 1
