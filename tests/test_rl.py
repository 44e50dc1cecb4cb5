"""RL training, loading and behaviour cloning (agents.training, agents.imitation, bjadwa train).

Runs are tiny (a few thousand steps, 16-32 unit networks) so the file stays within a small CPU
budget; Gymnasium's Pendulum stands in where the check is about SB3 plumbing, not the task.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from agents.imitation import Demonstrations, behaviour_clone, collect_demonstrations  # noqa: E402
from agents.training import algorithm_class, load_policy, read_learning_curve, train  # noqa: E402

TINY_PPO = {"n_steps": 256, "batch_size": 128, "n_epochs": 2,
            "policy_kwargs": {"net_arch": {"pi": [16, 16], "vf": [16, 16]}}}
TINY_SAC = {"learning_starts": 300, "batch_size": 64, "policy_kwargs": {"net_arch": [16, 16]}}


class PendulumController:
    """A scripted 'expert' for Pendulum: a smooth deterministic function of the observation."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        cos_t, sin_t, omega = obs
        torque = -2.0 * np.tanh(1.5 * np.arctan2(sin_t, cos_t) + 0.4 * omega)
        return np.array([torque], dtype=np.float32), state


@pytest.fixture(scope="module")
def pendulum_demos() -> Demonstrations:
    return collect_demonstrations("Pendulum-v1", n_episodes=12, seed=3, policy=PendulumController())


def _mean_return(model, env_id: str, n: int, seed: int) -> float:
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(gym.make(env_id))
    env.reset(seed=seed)
    mean, _ = evaluate_policy(model, env, n_eval_episodes=n, deterministic=True)
    env.close()
    return float(mean)


def test_ppo_trains_saves_reloads_and_evaluates(tmp_path):
    model = train("ppo", "Pendulum-v1", total_timesteps=2048, n_envs=2, seed=0, log_dir=tmp_path,
                  hyperparams=TINY_PPO, eval_freq=1024, n_eval_episodes=2, checkpoint_freq=1024,
                  progress_bar=False, verbose=0)
    for name in ("final_model.zip", "best_model.zip", "progress.csv", "run.json",
                 "checkpoints/ppo_2048_steps.zip"):
        assert (tmp_path / name).is_file(), name
    assert list(tmp_path.glob("events.out.tfevents.*")), "no TensorBoard log"
    curve = read_learning_curve(tmp_path)
    assert list(curve["timesteps"]) == [1024, 2048]
    assert np.all(np.isnan(curve["success_rate"]))  # Pendulum reports no is_success
    env = gym.make("Pendulum-v1")
    reloaded = load_policy(tmp_path / "final_model.zip", env)
    obs, _ = env.reset(seed=1)
    np.testing.assert_array_equal(reloaded.predict(obs, deterministic=True)[0],
                                  model.predict(obs, deterministic=True)[0])
    assert np.isfinite(_mean_return(reloaded, "Pendulum-v1", 1, seed=5))


def test_sac_trains_saves_reloads_and_evaluates(tmp_path):
    model = train("sac", "Pendulum-v1", total_timesteps=1000, n_envs=1, seed=0, log_dir=tmp_path,
                  hyperparams=TINY_SAC, eval_freq=1000, n_eval_episodes=1, checkpoint_freq=0,
                  progress_bar=False, verbose=0)
    assert model.num_timesteps == 1000
    reloaded = load_policy(tmp_path / "final_model.zip", gym.make("Pendulum-v1"))  # algo read from file
    assert type(reloaded).__name__ == "SAC"
    assert np.isfinite(_mean_return(reloaded, "Pendulum-v1", 1, seed=5))


def test_training_is_reproducible_from_the_seed(tmp_path):
    kwargs = dict(total_timesteps=512, n_envs=1, seed=4, hyperparams=TINY_PPO, eval_freq=0,
                  checkpoint_freq=0, progress_bar=False, verbose=0)
    a = train("ppo", "Pendulum-v1", log_dir=tmp_path / "a", **kwargs)
    b = train("ppo", "Pendulum-v1", log_dir=tmp_path / "b", **kwargs)
    for (name, pa), pb in zip(a.policy.state_dict().items(), b.policy.state_dict().values(), strict=True):
        assert np.array_equal(pa.numpy(), pb.numpy()), name


def test_unknown_algo_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match=r"unknown algo 'dqn'.*ppo, sac"):
        train("dqn", "Pendulum-v1", total_timesteps=100, log_dir=tmp_path)
    with pytest.raises(ValueError, match="unknown algo"):
        algorithm_class("td3")
    from agents.cli import main

    assert main(["train", "--algo", "a2c", "--env", "Pendulum-v1"]) == 2


def test_model_for_the_wrong_observation_space_is_a_clear_error(tmp_path):
    train("ppo", "Pendulum-v1", total_timesteps=256, n_envs=1, seed=0, log_dir=tmp_path,
          hyperparams=TINY_PPO, eval_freq=0, checkpoint_freq=0, progress_bar=False, verbose=0)
    other = gym.make("MountainCarContinuous-v0")
    with pytest.raises(ValueError, match=r"observation space Box\(.*\(3,\).*but the env has observation "
                                         r"space Box\(.*\(2,\)"):
        load_policy(tmp_path / "final_model.zip", other)
    with pytest.raises(ValueError, match="model file not found"):
        load_policy(tmp_path / "missing.zip", other)
    (tmp_path / "junk.zip").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a stable-baselines3 model file"):
        load_policy(tmp_path / "junk.zip", other)


def test_demonstrations_are_seeded_and_round_trip(tmp_path, pendulum_demos):
    d = pendulum_demos
    assert d.n_episodes == 12 and list(d.seeds) == list(range(3, 15))
    assert len(d.observations) == d.lengths.sum() == 12 * 200  # Pendulum's time limit
    assert d.observations.dtype == np.float32 and d.actions.shape == (2400, 1)
    episode_sums = np.add.reduceat(d.rewards.astype(float), d.episode_starts)
    np.testing.assert_allclose(d.returns, episode_sums, rtol=1e-5)
    again = collect_demonstrations("Pendulum-v1", n_episodes=2, seed=3, policy=PendulumController())
    np.testing.assert_array_equal(again.observations, d.observations[:400])
    path = d.save(tmp_path / "demos.npz")
    loaded = Demonstrations.load(path)
    for name in ("observations", "actions", "rewards", "episode_starts", "returns", "successes", "seeds"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(d, name))
    assert loaded.env_id == "Pendulum-v1"
    train_d, val_d = d.split(0.25, seed=0)
    assert train_d.n_episodes == 9 and val_d.n_episodes == 3
    assert not set(train_d.seeds) & set(val_d.seeds)
    rtg = d.returns_to_go(0.9)
    s, r = d.episode_starts[1], d.rewards
    assert rtg[s] == pytest.approx(r[s] + 0.9 * rtg[s + 1])
    assert rtg[s - 1] == pytest.approx(r[s - 1])  # the last step of episode 0 does not see episode 1


@pytest.mark.parametrize("algo, hyperparams", [("ppo", {"policy_kwargs": {"net_arch": {"pi": [32, 32],
                                                                                          "vf": [32, 32]}}}),
                                               ("sac", {"policy_kwargs": {"net_arch": [32, 32]}})])
def test_behaviour_cloning_lowers_the_loss_and_tracks_held_out_actions(pendulum_demos, algo, hyperparams):
    model = behaviour_clone(pendulum_demos, algo=algo, epochs=40, seed=0, held_out=0.25, batch_size=64,
                            learning_rate=3e-3, hyperparams=hyperparams)
    h = model.bc_history
    assert h["train_loss"][-1] < 0.2 * h["train_loss"][0]
    assert min(h["val_loss"]) < h["val_loss"][0]
    # the deterministic policy's actions on held-back episodes follow the expert's
    _, val = pendulum_demos.split(0.25, seed=0)
    pred, _ = model.predict(val.observations, deterministic=True)
    mse = float(np.mean((pred - val.actions) ** 2))
    assert mse < 0.05 * float(np.var(val.actions)), (mse, float(np.var(val.actions)))
    assert mse == pytest.approx(h["val_action_mse"][h["best_epoch"]], rel=1e-4)
    if algo == "ppo":
        assert h["value_loss"][-1] < h["value_loss"][0]
        assert float(model.policy.log_std.detach().mean()) == pytest.approx(-1.6)


def test_behaviour_cloning_is_reproducible(pendulum_demos):
    a = behaviour_clone(pendulum_demos, epochs=3, seed=1, hyperparams={"policy_kwargs": {"net_arch": [16]}})
    b = behaviour_clone(pendulum_demos, epochs=3, seed=1, hyperparams={"policy_kwargs": {"net_arch": [16]}})
    assert a.bc_history["train_loss"] == b.bc_history["train_loss"]


def test_ppo_fine_tuning_starts_from_the_clone_and_warms_up_the_critic(tmp_path, pendulum_demos):
    arch = {"policy_kwargs": {"net_arch": {"pi": [16, 16], "vf": [16, 16]}}}
    bc = behaviour_clone(pendulum_demos, epochs=5, seed=0, hyperparams=arch)
    before = {k: v.clone() for k, v in bc.policy.state_dict().items()}
    tuned = train("ppo", "Pendulum-v1", total_timesteps=512, n_envs=1, seed=0, log_dir=tmp_path, init=bc,
                  hyperparams={**TINY_PPO, **arch}, vf_warmup_steps=512, eval_freq=0, checkpoint_freq=0,
                  progress_bar=False, verbose=0)
    after = tuned.policy.state_dict()
    # actor frozen during the warm-up: identical to the clone; the critic moved
    for name in ("mlp_extractor.policy_net.0.weight", "action_net.weight", "log_std"):
        assert np.array_equal(after[name].numpy(), before[name].numpy()), name
    assert not np.array_equal(after["value_net.weight"].numpy(), before["value_net.weight"].numpy())
    with pytest.raises(ValueError, match="does not match"):
        train("ppo", "Pendulum-v1", total_timesteps=256, n_envs=1, log_dir=tmp_path / "x", init=bc,
              hyperparams={**TINY_PPO, "policy_kwargs": {"net_arch": [8]}}, eval_freq=0, checkpoint_freq=0,
              progress_bar=False, verbose=0)


def test_import_agents_does_not_import_torch():
    code = ("import sys, agents; assert 'torch' not in sys.modules; "
            "assert 'stable_baselines3' not in sys.modules; agents.train; assert 'torch' not in sys.modules; "
            "print(agents.behaviour_clone.__name__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[1])
    assert out.stdout.strip() == "behaviour_clone"


def test_ppo_on_a_bjadwa_scenario_with_its_config(tmp_path):
    pytest.importorskip("bjadwa_env")
    config = {"observation": {"lidar_beams": 8}}
    train("ppo", "bjadwa/Oncoming-v0", total_timesteps=512, n_envs=2, seed=0, log_dir=tmp_path, config=config,
          hyperparams=TINY_PPO, eval_freq=512, n_eval_episodes=1, checkpoint_freq=0, progress_bar=False,
          verbose=0)
    curve = read_learning_curve(tmp_path)
    assert curve["success_rate"].shape == (1,) and np.isfinite(curve["success_rate"]).all()
    from agents.training import make_env

    small, default = make_env("bjadwa/Oncoming-v0", config), make_env("bjadwa/Oncoming-v0")
    model = load_policy(tmp_path / "final_model.zip", small)
    obs, _ = small.reset(seed=0)
    assert small.action_space.contains(model.predict(obs, deterministic=True)[0])
    with pytest.raises(ValueError, match="observation space"):  # 8 lidar beams vs the default
        load_policy(tmp_path / "final_model.zip", default)


class LaneKeeper:
    """Scripted driver for a bjadwa env: steady speed, steer against the heading error."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        flat = obs["state"] if isinstance(obs, dict) else obs
        return np.array([0.6, np.clip(-3.0 * flat[3] - flat[2], -1, 1)], dtype=np.float32), state


def test_dict_observations_clone_save_and_fine_tune(tmp_path):
    pytest.importorskip("bjadwa_env")
    config = {"observation": {"type": "dict", "lidar_beams": 8, "movers": 2}}
    demos = collect_demonstrations("bjadwa/Oncoming-v0", n_episodes=3, seed=0, config=config,
                                   policy=LaneKeeper())
    assert isinstance(demos.observations, dict) and set(demos.observations) == {"state", "movers"}
    assert demos.observations["movers"].shape == (demos.n_steps, 10)
    loaded = Demonstrations.load(demos.save(tmp_path / "d.npz"))
    np.testing.assert_array_equal(loaded.observations["movers"], demos.observations["movers"])
    assert loaded.config == config
    arch = {"policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}}}
    model = behaviour_clone(loaded, epochs=3, seed=0, held_out=0.34, hyperparams=arch)
    assert type(model.policy).__name__ == "MultiInputActorCriticPolicy"
    assert model.bc_history["train_loss"][-1] < model.bc_history["train_loss"][0]
    tuned = train("ppo", "bjadwa/Oncoming-v0", total_timesteps=256, n_envs=1, seed=0, log_dir=tmp_path / "ft",
                  config=config, init=model, hyperparams={**TINY_PPO, **arch}, eval_freq=0, checkpoint_freq=0,
                  progress_bar=False, verbose=0)
    assert tuned.observation_space == model.observation_space


@pytest.fixture(scope="module")
def crossing_expert_demos() -> Demonstrations:
    pytest.importorskip("agents.expert")
    return collect_demonstrations("bjadwa/Crossing-v0", n_episodes=4, seed=0)  # ExpertPolicy by default


def test_expert_demonstrations_clone_and_compare_beside_the_expert(tmp_path, crossing_expert_demos):
    demos = crossing_expert_demos
    assert demos.meta["policy"] == "ExpertPolicy" and demos.n_episodes == 4
    assert demos.success_rate > 0  # the expert reaches the goal
    model = behaviour_clone(demos, epochs=30, seed=0, held_out=0.25, batch_size=64, learning_rate=3e-3,
                            hyperparams={"policy_kwargs": {"net_arch": {"pi": [64, 64], "vf": [64, 64]}}})
    h = model.bc_history
    assert h["train_loss"][-1] < 0.5 * h["train_loss"][0]
    _, held_out = demos.split(0.25, seed=0)
    pred, _ = model.predict(held_out.observations, deterministic=True)
    # on an episode it never saw, the clone's actions are much closer to the expert's than the
    # best constant guess (the training actions' mean) is
    baseline = float(np.mean((held_out.actions - demos.split(0.25, seed=0)[0].actions.mean(axis=0)) ** 2))
    assert float(np.mean((pred - held_out.actions) ** 2)) < 0.5 * baseline
    model.save(tmp_path / "bc.zip")
    from agents.evaluation import compare

    comparison = compare({"expert": "expert", "bc": str(tmp_path / "bc.zip")}, "bjadwa/Crossing-v0",
                         n_episodes=1, seed=50)
    assert set(comparison.reports) == {"expert", "bc"}
    assert "bc" in comparison.table() and "expert" in comparison.table()


def test_cli_train_from_dagger_behaviour_cloning(tmp_path, capsys):
    pytest.importorskip("agents.expert")
    import json

    from agents.cli import main

    args = ["train", "--algo", "ppo", "--env", "bjadwa/Crossing-v0", "--timesteps", "256", "--n-envs", "1",
            "--init", "bc", "--demos", "2", "--dagger-rounds", "1", "--bc-epochs", "2", "--vf-warmup", "128",
            "--eval-freq", "0", "--checkpoint-freq", "0", "--no-progress", "--log-dir", str(tmp_path),
            "--hyperparams", json.dumps(TINY_PPO)]
    assert main(args) == 0
    for name in ("demos.npz", "bc_model.zip", "final_model.zip", "progress.csv"):
        assert (tmp_path / name).is_file(), name
    assert Demonstrations.load(tmp_path / "demos.npz").n_episodes == 2
    assert "behaviour cloning" in capsys.readouterr().out


def test_cli_train_sac_from_dagger_clones_a_sac_policy(tmp_path):
    pytest.importorskip("agents.expert")
    import json

    from stable_baselines3 import SAC

    from agents.cli import main

    args = ["train", "--algo", "sac", "--env", "bjadwa/Crossing-v0", "--timesteps", "64", "--n-envs", "1",
            "--init", "bc", "--demos", "2", "--dagger-rounds", "1", "--bc-epochs", "2",
            "--eval-freq", "0", "--checkpoint-freq", "0", "--no-progress", "--log-dir", str(tmp_path),
            "--hyperparams", json.dumps({**TINY_SAC, "learning_starts": 32})]
    assert main(args) == 0
    assert isinstance(SAC.load(tmp_path / "bc_model.zip"), SAC)      # the clone is SAC's actor, not PPO's
    assert isinstance(SAC.load(tmp_path / "final_model.zip"), SAC)


def test_dagger_keeps_the_budget_and_can_return_the_best_iterate():
    from agents.imitation import dagger

    arch = {"policy_kwargs": {"net_arch": {"pi": [16], "vf": [16]}}}
    model, demos = dagger("Pendulum-v1", n_episodes=5, rounds=2, seed=0, expert=PendulumController(),
                          epochs=2, keep="best", hyperparams=arch)
    assert demos.n_episodes == 5 and list(demos.seeds) == [0, 1, 2, 3, 4]
    assert [r["episodes"] for r in model.bc_history["rounds"]] == [2, 2, 1]  # expert-driven, then 2 rounds
    assert model.bc_history["selected"] == 1  # no is_success in Pendulum: the later iterate wins the tie
    with pytest.raises(ValueError, match="keep"):
        dagger("Pendulum-v1", n_episodes=2, rounds=1, expert=PendulumController(), keep="first")
