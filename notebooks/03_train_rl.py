# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 03 — Training RL agents against the planner expert
#
# This notebook trains a [stable-baselines3](https://stable-baselines3.readthedocs.io) PPO agent on
# `bjadwa/Oncoming-v0` (the paper's oncoming-car scenario, Fig. 16), clones the BJA* + improved DWA
# expert by behaviour cloning, fine-tunes the clone with PPO, and puts all of them beside the expert
# and the classic A* + DWA baseline in one comparison table.
#
# Budgets come from the `BJADWA_QUICK` environment variable: `BJADWA_QUICK=1` (what CI uses) runs a few
# thousand steps only, so the numbers it prints say nothing about what the methods can reach — see
# `benchmarks/rl.py` and the docs' *RL and imitation* pages for the measured runs.
#
# **Security note.** A stable-baselines3 `.zip` contains pickled Python objects; loading it
# (`load_policy`, or a `.zip` spec in `compare`) runs code from the file. Load only model files you
# trust — here, the ones this notebook just wrote.

# %%
import os
import tempfile
from pathlib import Path

import gymnasium as gym
import matplotlib.pyplot as plt

import bjadwa_env  # noqa: F401  (registers the bjadwa/* ids)
from agents import (
    BCOptions,
    behaviour_clone,
    collect_demonstrations,
    load_policy,
    plot_learning_curves,
    train,
)
from agents.evaluation import compare

QUICK = os.environ.get("BJADWA_QUICK", "0") == "1"
ENV_ID = "bjadwa/Oncoming-v0"
PPO_STEPS = 2_048 if QUICK else 200_000        # PPO from scratch
FINETUNE_STEPS = 2_048 if QUICK else 200_000   # PPO from the behaviour-cloned policy
N_DEMOS = 3 if QUICK else 100                  # expert episodes for behaviour cloning
BC_EPOCHS = 3 if QUICK else 50
N_EVAL = 2 if QUICK else 50                    # evaluation episodes per policy
EVAL_FREQ = 1_024 if QUICK else 20_000
RUNS = Path(tempfile.mkdtemp(prefix="bjadwa_rl_")) if QUICK else Path("runs/notebook_03")
print("quick" if QUICK else "full", "budgets; outputs in", RUNS)

# %% [markdown]
# ## 1. PPO from scratch
#
# `train` runs SB3 PPO on two `SubprocVecEnv` workers, evaluates on a separate seeded env every
# `eval_freq` steps (success rate from `info["is_success"]`), and writes CSV + TensorBoard logs,
# checkpoints, `best_model.zip` and `final_model.zip` into `log_dir`.

# %%
ppo = train("ppo", ENV_ID, total_timesteps=PPO_STEPS, n_envs=2, seed=0, log_dir=RUNS / "ppo",
            eval_freq=EVAL_FREQ, n_eval_episodes=N_EVAL, progress_bar=False, verbose=0)
written = sorted(p.name for p in (RUNS / "ppo").iterdir())
assert {"final_model.zip", "best_model.zip", "run.json"} <= set(written), written
assert ppo.num_timesteps >= PPO_STEPS
print(written)

# %% [markdown]
# ## 2. Behaviour cloning from the expert
#
# `collect_demonstrations` rolls out `ExpertPolicy` (BJA* + improved DWA, with privileged access to the
# map and the movers) and records what the agent would have seen and what the expert did.
# `behaviour_clone` fits the SB3 policy network to it in plain torch, holding out whole episodes to
# measure generalisation (`BCOptions` holds the training settings, each with its documented default).

# %%
demos = collect_demonstrations(ENV_ID, n_episodes=N_DEMOS, seed=0)
print(f"{demos.n_episodes} episodes, {demos.n_steps} steps, expert success {demos.success_rate:.0%}")
assert demos.n_episodes == N_DEMOS and demos.success_rate >= 2 / 3
bc = behaviour_clone(demos, BCOptions(algo="ppo", epochs=BC_EPOCHS, held_out=0.2), seed=0)
bc.save(RUNS / "bc_model.zip")
h = bc.bc_history
plt.figure(figsize=(5, 3))
plt.plot(h["train_loss"], label="train")
plt.plot(h["val_loss"], label="held-out episodes")
plt.yscale("log")
plt.xlabel("epoch")
plt.ylabel("action MSE")
plt.legend()
plt.title("behaviour cloning")
plt.show()
assert h["train_loss"][-1] < h["train_loss"][0], "the cloning loss falls"

# %% [markdown]
# ## 3. PPO fine-tuning from the clone
#
# `init=bc` copies the cloned weights; `vf_warmup_steps` first trains the critic with the actor frozen so
# that the first policy-gradient updates do not wreck the cloned behaviour.

# %%
ppo_bc = train("ppo", ENV_ID, total_timesteps=FINETUNE_STEPS, n_envs=2, seed=0,
               log_dir=RUNS / "ppo_bc", init=bc, vf_warmup_steps=FINETUNE_STEPS // 4,
               hyperparams={"learning_rate": 1e-4, "clip_range": 0.1},
               eval_freq=EVAL_FREQ, n_eval_episodes=N_EVAL, progress_bar=False, verbose=0)
fig = plot_learning_curves({"PPO": RUNS / "ppo", "PPO from BC": RUNS / "ppo_bc"},
                           references={"expert (demos)": demos.success_rate})
plt.show()

# %% [markdown]
# ## 4. One comparison
#
# `compare` evaluates every policy on the same seeded episodes — the planner expert, the classic
# baseline and the learned policies (given as `.zip` paths, loaded with `load_policy`).

# %%
specs = {"expert": "expert", "classic": "classic", "bc": str(RUNS / "bc_model.zip"),
         "ppo": str(RUNS / "ppo" / "final_model.zip"), "ppo+bc": str(RUNS / "ppo_bc" / "final_model.zip")}
comparison = compare(specs, ENV_ID, n_episodes=N_EVAL, seed=1000)
print(comparison.table())
aggs = {name: report.aggregates() for name, report in comparison.reports.items()}
assert set(aggs) == set(specs) and all(a["episodes"] == N_EVAL for a in aggs.values())
assert aggs["expert"]["success_rate"] >= 0.5 and aggs["expert"]["at_fault_rate"] == 0.0

# %% [markdown]
# A saved model reloads for use outside `compare`:

# %%
env = gym.make(ENV_ID)
policy = load_policy(RUNS / "ppo_bc" / "final_model.zip", env)
obs, info = env.reset(seed=7)
done, steps = False, 0
while not done:
    action, _ = policy.predict(obs, deterministic=True)
    assert env.action_space.contains(action)
    obs, reward, terminated, truncated, info = env.step(action)
    done, steps = terminated or truncated, steps + 1
env.close()
print(f"{steps} steps, success: {info['is_success']}")
