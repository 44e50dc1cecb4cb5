"""The ``"conflict"`` observation (time to conflict with the ego's heading line) and the Crossing
cloning options (helper rl5)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import bjadwa_env  # noqa: F401  (registers the envs)
from bjadwa_env.observation import _mover_conflicts


def conflicts_of(state, pos, vel, radius, half_w=0.2, horizon=10.0, rng=10.0, v_scale=2.0, k=None):
    pos, vel = np.asarray(pos, float), np.asarray(vel, float)
    out = np.zeros((k or len(pos), 7), dtype=np.float32)
    _mover_conflicts(out, np.asarray(state, float), pos, vel, np.ones(len(pos), bool),
                     np.full(len(pos), float(radius)), np.array([half_w, horizon, rng, v_scale]))
    return out


def test_conflict_features_of_a_crossing_mover_match_hand_computation():
    # ego at the origin heading +x, standing; a mover 5 m ahead, 2 m to the right, moving left
    # (+y) at 1 m/s: corridor half width 0.2 + 0.3 = 0.5, so it is inside from t = 1.5 s to 2.5 s
    out = conflicts_of([0, 0, 0, 0, 0], [[5.0, -2.0]], [[0.0, 1.0]], radius=0.3)[0]
    closing = 2.0 / np.hypot(5.0, 2.0) / 2.0      # -(p . v_rel) / |p| / v_scale
    np.testing.assert_allclose(out, [0.15, 0.25, 0.5, 1.0, closing, 0.2, 0.5], atol=1e-6)


def test_conflict_features_are_in_the_ego_frame():
    # the same scene rotated by 90 degrees (ego heading +y) gives the same features
    a = conflicts_of([0, 0, 0, 0.4, 0], [[5.0, -2.0]], [[0.0, 1.0]], radius=0.3)
    b = conflicts_of([1.0, 2.0, 0.5 * np.pi, 0.4, 0], [[1.0 + 2.0, 2.0 + 5.0]], [[-1.0, 0.0]], radius=0.3)
    np.testing.assert_allclose(a, b, atol=1e-6)


def test_a_mover_that_has_crossed_or_runs_parallel_has_no_conflict():
    # rows come nearest first: 5 m, 5.4 m, 6 m
    out = conflicts_of([0, 0, 0, 0, 0], [[5.0, 2.0], [3.0, 4.0], [6.0, 0.1]],
                       [[0.0, 1.0], [1.0, 0.0], [1.0, 0.0]], radius=0.3)
    np.testing.assert_allclose(out[0, :4], [1, 1, 0, 0])       # parallel, outside the corridor
    np.testing.assert_allclose(out[1, :4], [1, 1, 0, 0])       # left the corridor already
    np.testing.assert_allclose(out[2, :4], [0, 1, 1, 1])       # parallel, inside: in conflict all along
    # a mover beyond the horizon: entry time saturates, no conflict flag
    far = conflicts_of([0, 0, 0, 0, 0], [[5.0, -30.0]], [[0.0, 1.0]], radius=0.3)[0]
    assert far[0] == 1.0 and far[3] == 0.0


def test_conflict_observation_in_the_env_follows_the_mover_rows():
    env = gym.make("bjadwa/Crossing-v0", config={"observation": {"type": "conflict", "movers": 4}})
    obs, _ = env.reset(seed=7)
    assert set(obs) == {"state", "movers", "conflicts"} and obs["conflicts"].shape == (28,)
    dict_env = gym.make("bjadwa/Crossing-v0", config={"observation": {"type": "dict", "movers": 4}})
    ref, _ = dict_env.reset(seed=7)
    for _ in range(40):
        action = np.array([0.2, 0.0], dtype=np.float32)
        obs, *_ = env.step(action)
        ref, *_ = dict_env.step(action)
        assert env.observation_space.contains(obs)
        np.testing.assert_array_equal(obs["movers"], ref["movers"])   # the "dict" part is unchanged
        np.testing.assert_array_equal(obs["state"], ref["state"])
        movers, conflicts = obs["movers"].reshape(4, 5), obs["conflicts"].reshape(4, 7)
        assert np.all(conflicts[movers[:, 4] == 0] == 0)              # absent rows stay zero
        # the closing speed is the relative velocity's component towards the ego
        present = movers[:, 4] == 1
        p, v = movers[present, :2] * 10.0, movers[present, 2:4] * 2.0
        closing = -(p * v).sum(1) / np.linalg.norm(p, axis=1) / 2.0
        np.testing.assert_allclose(conflicts[present, 4], np.clip(closing, -1, 1), atol=1e-5)
    # a traffic car crosses the side road within the horizon in this dense scene
    assert obs["conflicts"].reshape(4, 7)[:, 3].any()


def test_conflict_observation_config_is_validated():
    with pytest.raises(ValueError, match="conflict_horizon"):
        gym.make("bjadwa/Crossing-v0", config={"observation": {"type": "conflict", "conflict_horizon": 0}})
    with pytest.raises(ValueError, match="type"):
        gym.make("bjadwa/Crossing-v0", config={"observation": {"type": "ttc"}})
    # the default observation is still the flat Box
    assert isinstance(gym.make("bjadwa/Crossing-v0").observation_space, gym.spaces.Box)


class SaturatingController:
    """A scripted Pendulum 'expert' that often commands the torque bound (±2), like the
    Crossing expert's full stop and full throttle."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        cos_t, sin_t, omega = obs
        torque = np.clip(-6.0 * np.arctan2(sin_t, cos_t) - 1.0 * omega, -2.0, 2.0)
        return np.array([torque], dtype=np.float32), state


@pytest.fixture(scope="module")
def saturated_demos():
    from agents.imitation import collect_demonstrations

    return collect_demonstrations("Pendulum-v1", n_episodes=6, seed=5, policy=SaturatingController())


def test_bound_error_is_one_sided_at_the_bounds_only():
    import torch

    from agents.bc import _bound_error

    low, high = torch.tensor([-1.0, -1.0]), torch.tensor([1.0, 1.0])
    labels = torch.tensor([[-1.0, 1.0], [-1.0, 1.0], [0.2, -0.5]])
    predicted = torch.tensor([[-1.4, 1.3], [-0.8, 0.7], [-0.3, -1.5]])
    err = _bound_error(predicted, labels, low, high)
    # beyond the label's bound: no error; inside it: the plain error; interior labels: two-sided
    np.testing.assert_allclose(err.numpy(), [[0.0, 0.0], [0.2, -0.3], [-0.5, -1.0]], atol=1e-6)


def test_bound_labels_fit_saturated_labels_to_the_bound(saturated_demos):
    from agents.imitation import behaviour_clone

    arch = {"policy_kwargs": {"net_arch": {"pi": [64, 64], "vf": [16]}}}
    at_bound = np.abs(saturated_demos.actions[:, 0]) >= 2.0 - 1e-6
    assert 0.3 < at_bound.mean() < 0.95                   # the controller does saturate, not always
    exact = {}
    for bound_labels in (False, True):
        model = behaviour_clone(saturated_demos, epochs=80, seed=0, hyperparams=arch, held_out=0.0,
                                value_pretrain=False, bound_labels=bound_labels)
        pred, _ = model.predict(saturated_demos.observations, deterministic=True)   # clipped to the box
        shortfall = 2.0 - np.abs(pred[at_bound, 0])       # how much weaker than the expert's command
        exact[bound_labels] = (float(np.mean(shortfall <= 1e-6)), float(np.mean(shortfall)))
    # a two-sided fit leaves many of the saturated states just inside the bound (a weaker command
    # than the expert's); the one-sided fit reproduces the expert's saturated command in most of them
    assert exact[True][0] > 0.8 and exact[True][0] > exact[False][0] + 0.2, exact
    assert exact[True][1] < 0.6 * exact[False][1], exact


def test_bound_labels_need_ppo_with_a_point_loss(saturated_demos):
    from agents.imitation import behaviour_clone

    with pytest.raises(ValueError, match="bound_labels"):
        behaviour_clone(saturated_demos, epochs=1, loss="nll", bound_labels=True)


def test_dagger_reuses_initial_demonstrations_and_checks_them(saturated_demos):
    from agents.imitation import dagger

    arch = {"policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}}}
    first = saturated_demos.subset(np.arange(3))           # seeds 5, 6, 7
    model, demos = dagger("Pendulum-v1", n_episodes=4, rounds=[1], seed=5, expert=SaturatingController(),
                          epochs=1, hyperparams=arch, initial=first)
    np.testing.assert_array_equal(demos.seeds, [5, 6, 7, 8])
    np.testing.assert_array_equal(demos.actions[:first.n_steps], first.actions)  # not recorded again
    with pytest.raises(ValueError, match="initial demonstrations"):
        dagger("Pendulum-v1", n_episodes=5, rounds=[1], seed=5, expert=SaturatingController(), epochs=1,
               hyperparams=arch, initial=first)          # 4 expert-driven episodes needed, 3 given


def test_patience_stops_early_and_keeps_the_best_epoch(saturated_demos):
    from agents.imitation import behaviour_clone

    arch = {"policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}}}
    full = behaviour_clone(saturated_demos, epochs=40, seed=0, hyperparams=arch, held_out=0.34,
                           learning_rate=3e-2, value_pretrain=False)
    early = behaviour_clone(saturated_demos, epochs=40, seed=0, hyperparams=arch, held_out=0.34,
                            learning_rate=3e-2, value_pretrain=False, patience=3)
    h, e = full.bc_history, early.bc_history
    n = len(e["val_loss"])
    assert n == e["best_epoch"] + 4 < 40                  # stopped 3 epochs after its best one
    assert e["val_loss"][:n] == h["val_loss"][:n]         # the same run up to there
    assert e["best_epoch"] == int(np.argmin(e["val_loss"]))
    with pytest.raises(ValueError, match="patience"):
        behaviour_clone(saturated_demos, epochs=2, patience=0)
