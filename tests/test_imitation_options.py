"""The option dataclasses of behaviour cloning and DAgger (agents.bc.BCOptions,
agents.aggregation.DAggerOptions): validation, routing of keyword changes, the DAgger budget, and
that options and keywords train the same clone bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents import imitation  # noqa: E402
from agents.aggregation import DAggerOptions, dagger  # noqa: E402
from agents.bc import BCOptions, behaviour_clone  # noqa: E402
from agents.demonstrations import Demonstrations, collect_demonstrations  # noqa: E402

ARCH = {"policy_kwargs": {"net_arch": {"pi": [16], "vf": [8]}}}


class PendulumController:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        cos_t, sin_t, omega = obs
        return np.array([-2.0 * np.tanh(1.5 * np.arctan2(sin_t, cos_t) + 0.4 * omega)], np.float32), state


@pytest.fixture(scope="module")
def demos() -> Demonstrations:
    return collect_demonstrations("Pendulum-v1", n_episodes=4, seed=2, policy=PendulumController(),
                                  progress=False)


@pytest.mark.parametrize("kwargs, match", [
    ({"algo": "dqn"}, "unknown algo"), ({"loss": "huber"}, "unknown loss"), ({"epochs": 0}, "epochs"),
    ({"epochs": 2.0}, "epochs"), ({"batch_size": 0}, "batch_size"),
    ({"learning_rate": -1.0}, "learning_rate"), ({"held_out": 1.0}, "held_out"),
    ({"held_out": -0.1}, "held_out"), ({"keyframe_weight": np.nan}, "keyframe"),
    ({"patience": 0}, "patience"), ({"loss": "ce"}, "action_grid"), ({"action_grid": 3}, "action_grid"),
    ({"algo": "sac", "action_grid": (3, 5)}, "ppo"), ({"loss": "nll", "bound_labels": True}, "bound_labels"),
    ({"torch_threads": 0}, "torch_threads")])
def test_bc_options_refuse_bad_fields_by_name(kwargs, match):
    with pytest.raises(ValueError, match=match):
        BCOptions(**kwargs)


def test_bc_options_defaults_and_replace():
    opts = BCOptions(algo="PPO")
    assert opts.algo == "ppo" and opts.effective_loss == "mse"
    assert BCOptions(action_grid=(3, 5)).effective_loss == "ce"
    changed = opts.replace(epochs=7)
    assert changed.epochs == 7 and opts.epochs == 50          # a copy; the original is frozen
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.epochs = 3
    with pytest.raises(ValueError, match="unknown behaviour-cloning option.*'epoch'"):
        opts.replace(epoch=3)
    with pytest.raises(ValueError, match="BCOptions"):
        behaviour_clone(None, "ppo")


@pytest.mark.parametrize("kwargs, match", [
    ({"keep": "first"}, "keep"), ({"failure_weight": -1.0}, "failure_weight"),
    ({"failure_horizon": 0}, "failure_horizon"), ({"select_episodes": -1}, "select_episodes"),
    ({"clone_candidates": 0}, "clone_candidates"), ({"clone_candidates": 2}, "clone_candidates"),
    ({"failure_drop": -1}, "failure_drop"), ({"rounds": -1}, "rounds"), ({"rounds": [2, 0]}, "rounds"),
    ({"rounds": "x"}, "rounds"), ({"bc": {"epochs": 2}}, "BCOptions")])
def test_dagger_options_refuse_bad_fields_by_name(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DAggerOptions(**kwargs)


def test_dagger_options_budget_and_routing():
    assert DAggerOptions(rounds=2).budget(10) == (5, [3, 2])
    assert DAggerOptions(rounds=0).budget(4) == (4, [])
    assert DAggerOptions(rounds=[1, 2]).budget(5) == (2, [1, 2])
    with pytest.raises(ValueError, match="no expert-driven"):
        DAggerOptions(rounds=[3, 2]).budget(5)
    with pytest.raises(ValueError, match="n_episodes"):
        DAggerOptions().budget(0)
    opts = DAggerOptions().replace(keep="best", select_episodes=4, epochs=3, patience=2)
    assert (opts.keep, opts.select_episodes, opts.bc.epochs, opts.bc.patience) == ("best", 4, 3, 2)
    assert opts.select and not DAggerOptions(keep="best").select
    with pytest.raises(ValueError, match="unknown DAgger option.*'epoch'"):
        opts.replace(epoch=3)


def _weights(model) -> list[np.ndarray]:
    return [v.detach().numpy().copy() for v in model.policy.state_dict().values()]


def test_options_and_keywords_train_the_same_clone(demos):
    kwargs = {"epochs": 3, "held_out": 0.25, "hyperparams": ARCH, "keyframe_weight": 1.0, "loss": "l1"}
    by_keywords = behaviour_clone(demos, seed=4, **kwargs)
    by_options = behaviour_clone(demos, BCOptions(**kwargs), seed=4)
    mixed = behaviour_clone(demos, BCOptions(epochs=3, hyperparams=ARCH), seed=4, held_out=0.25,
                            keyframe_weight=1.0, loss="l1")
    for a, b, c in zip(_weights(by_keywords), _weights(by_options), _weights(mixed), strict=True):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)
    assert by_keywords.bc_history == by_options.bc_history


def test_dagger_options_and_keywords_agree_and_the_old_module_re_exports(demos):
    run = {"seed": 0, "expert": PendulumController(), "progress": False}
    m1, d1 = dagger("Pendulum-v1", 3, rounds=1, epochs=2, hyperparams=ARCH, **run)
    options = DAggerOptions(rounds=1, bc=BCOptions(epochs=2, hyperparams=ARCH))
    m2, d2 = dagger("Pendulum-v1", 3, options, **run)
    np.testing.assert_array_equal(d1.actions, d2.actions)
    for a, b in zip(_weights(m1), _weights(m2), strict=True):
        np.testing.assert_array_equal(a, b)
    assert m1.bc_history["rounds"] == m2.bc_history["rounds"]
    assert imitation.dagger is dagger and imitation.behaviour_clone is behaviour_clone
    assert imitation.Demonstrations is Demonstrations and imitation.DAggerOptions is DAggerOptions


def test_agents_dagger_is_the_function_after_every_module_is_imported():
    import subprocess
    import sys

    code = ("import agents, agents.aggregation, agents.bc, agents.demonstrations, agents.imitation\n"
            "from agents import DAggerOptions, BCOptions, dagger, behaviour_clone\n"
            "assert callable(dagger) and callable(agents.dagger) and callable(behaviour_clone)\n")
    subprocess.run([sys.executable, "-c", code], check=True)
