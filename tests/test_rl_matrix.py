"""The benchmark scripts' smoke runs: ``benchmarks/rl.py --quick`` (every stage of the learned-vs-planner
matrix on every protocol scenario, tiny budgets) and ``benchmarks/feasibility.py --quick``; both
write to a scratch folder, never to the committed results."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

ROOT = Path(__file__).resolve().parents[1]
RL_JSON = ROOT / "benchmarks" / "results" / "rl.json"
POLICIES = ("expert", "classic", "bc", "ppo_bc", "ppo_scratch", "sac")


def _run(args: list[str]) -> str:
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "MPLBACKEND": "Agg",
           "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=3000)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return out.stdout


def _digest(path: Path) -> str | None:
    return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None


def test_rl_quick_runs_every_stage_on_every_scenario_into_a_scratch_dir(tmp_path):
    before = _digest(RL_JSON)
    scratch = ["--out", str(tmp_path / "rl_quick.json"), "--work", str(tmp_path / "work")]
    text = _run(["benchmarks/rl.py", "--quick", "--stage", "all", *scratch])
    assert _digest(RL_JSON) == before                     # the committed results are untouched
    results = json.loads((tmp_path / "rl_quick.json").read_text())
    assert set(results["compare"]) == {"Oncoming", "Crossing", "Mixed", "GridMap"}
    for name, entry in results["compare"].items():
        assert entry["protocol"] == "bjadwa-v0" and entry["eval_seed"] == 50_000
        assert set(entry["table"]) >= set(POLICIES), name
        for row in entry["table"].values():
            assert row["episodes"] == entry["eval_episodes"] and "cost" in row
        assert set(results["training"][name]) == {"ppo_scratch", "ppo_bc", "sac"}
        ppo_bc = results["training"][name]["ppo_bc"]   # stopped against the expert on development seeds
        assert ppo_bc["stop_target"]["seed"] == 30_000 and isinstance(ppo_bc["stop_confirmations"], list)
    assert results["compare"]["GridMap"]["config"]["maps"] == "test"
    assert results["compare"]["GridMap"]["train_config"]["maps"] == "train"
    assert results["bc"]["GridMap"]["train_config"]["maps"] == "train"
    gen = results["generalization"]["GridMap"]
    assert gen["train_config"]["maps"] == "train" and gen["test_config"]["maps"] == "test"
    assert set(gen["table"]) >= set(POLICIES)
    for row in gen["table"].values():
        assert set(row) == {"train", "test"}
    # the test column is the compare stage's measurement of the same episodes
    assert gen["table"]["expert"]["test"] == results["compare"]["GridMap"]["table"]["expert"]
    assert set(results["stages"]) == {"bc", "scratch", "finetune", "sac", "compare", "generalization"}
    for runs in results["stages"].values():          # one run of all four scenarios per stage
        assert list(runs) == ["Oncoming+Crossing+Mixed+GridMap"]
        assert runs["Oncoming+Crossing+Mixed+GridMap"]["wall_s"] > 0
    assert "GridMap" in text
    report = _run(["benchmarks/rl.py", "--quick", "--stage", "report", *scratch])
    assert "generalization" in report and "**bjadwa/Mixed-v0**" in report


def test_rl_quick_budget_estimates_the_full_run(tmp_path):
    _run(["benchmarks/rl.py", "--quick", "--stage", "budget", "--scenarios", "Mixed", "--out",
          str(tmp_path / "rl_quick.json"), "--work", str(tmp_path / "work")])
    budget = json.loads((tmp_path / "rl_quick_budget.json").read_text())
    mixed = budget["scenarios"]["Mixed"]
    assert set(mixed["stage_s"]) == {"bc", "scratch", "finetune", "sac", "compare", "generalization"}
    assert mixed["unit_costs"]["ppo_steps_per_s"] > 0 and mixed["unit_costs"]["sac_steps_per_s"] > 0
    assert budget["total_s"] == pytest.approx(sum(mixed["stage_s"].values()))
    assert budget["full_budget"]["eval_episodes"] == 200


def test_feasibility_quick_compares_the_time_limits(tmp_path):
    path = tmp_path / "feasibility_quick.json"
    _run(["benchmarks/feasibility.py", "--quick", "--out", str(path)])
    data = json.loads(path.read_text())
    rows = data["maps"]["map4"]
    assert set(rows) == {"fixed_100s", "path_derived", "max_goal_distance_40m"}
    for variant in rows.values():
        assert variant["aggregates"]["episodes"] == 2 and "timeout_rate" in variant["aggregates"]
        assert variant["time_limit"]["min"] >= 100.0
    episodes = (tmp_path / "episodes" / "feasibility_quick.csv").read_text().splitlines()
    assert len(episodes) == 1 + 2 * 3 and "time_limit" in episodes[0]


def test_quick_runs_refuse_to_write_into_the_record():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for script in ("benchmarks/rl.py", "benchmarks/feasibility.py"):
        out = subprocess.run([sys.executable, script, "--quick", "--record"], cwd=ROOT, env=env,
                             capture_output=True, text=True, timeout=600)
        assert out.returncode != 0 and "--record cannot be combined with a quick run" in out.stderr


def test_training_reward_weights_shape_training_configs_only():
    from benchmarks import rl

    obs = {"observation": {"type": "dict"}}
    trained = rl.train_config("GridMap", obs, {"collision": -30.0})
    assert trained == {"maps": "train", "observation": {"type": "dict"}, "reward": {"collision": -30.0}}
    assert "reward" not in rl.eval_config("GridMap", obs)          # the report keeps the protocol's reward
    assert rl.train_config("Mixed", None) == rl.eval_config("Mixed", None)
    import gymnasium as gym

    import bjadwa_env  # noqa: F401

    weights = {"collision": -30.0, "goal": 30.0}
    env = gym.make("bjadwa/Mixed-v0", config=rl.train_config("Mixed", None, weights))
    assert (env.unwrapped.config.reward.collision, env.unwrapped.config.reward.goal) == (-30.0, 30.0)
    assert env.unwrapped.config.reward.progress == 1.0             # weights not named keep their defaults
    env.close()


def test_a_recipes_teacher_is_the_expert_with_its_overrides_over_the_scene_preset():
    import gymnasium as gym

    import bjadwa_env  # noqa: F401
    from benchmarks import rl

    assert rl.teacher_factory(None) is None                         # DAgger's default: the expert
    with pytest.raises(ValueError, match="'dwa' and 'fusion'"):
        rl.teacher_factory({"dwa_config": {}})
    env = gym.make("bjadwa/Mixed-v0")
    env.reset(seed=0)
    make = rl.teacher_factory({"dwa": {"safety_margin": 0.2}, "fusion": {"relax_clearance": 1.0}})
    planner = make(env).make_planner(env.unwrapped)
    assert planner.dwa.config.safety_margin == 0.2
    assert planner.dwa.config.rest_horizon == 0.0                   # Mixed's preset kept where not overridden
    assert planner.config.relax_clearance == 1.0
    env.close()


def test_ppo_bc_stops_only_when_the_expert_episodes_confirm_a_matching_curve_evaluation():
    from types import SimpleNamespace

    import gymnasium as gym

    import bjadwa_env  # noqa: F401
    from agents.expert import ExpertPolicy
    from benchmarks import rl

    env_id, config = "bjadwa/Mixed-v0", {"movers": 0}
    env = gym.make(env_id, config=config)

    class StandStill:   # a model with the env's spaces that reaches no goal: every confirmation fails
        observation_space, action_space = env.observation_space, env.action_space

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros(2, dtype=np.float32), None

    env.close()
    target = rl.stop_target(env_id, config, 2)                 # the expert on seeds 30000, 30001
    assert target["seed"] == 30_000 and target["success_rate"] == 1.0
    target["time_to_goal"] += 1.0                              # so the expert itself is faster than it
    stop = rl.reached_expert(target, 0.1, env_id, config)
    stop.model = StandStill()
    curve_s = target["time_to_goal"] - 5.0                     # a curve evaluation faster than the target
    stop.parent = SimpleNamespace(evaluations_successes=[[True] * 19 + [False]],
                                  evaluations_length=[[curve_s / 0.1] * 20])
    assert stop._on_step() and stop.confirmations == []       # 95 % < the expert's 100 %: nothing run
    stop.parent.evaluations_successes.append([True] * 20)
    stop.parent.evaluations_length.append([(target["time_to_goal"] + 5.0) / 0.1] * 20)
    assert stop._on_step() and stop.confirmations == []       # as successful but slower: nothing run
    stop.parent.evaluations_successes.append([True] * 20)
    stop.parent.evaluations_length.append([curve_s / 0.1] * 20)
    assert stop._on_step()                                    # a match, not confirmed: the car stands still
    assert len(stop.confirmations) == 1 and not stop.confirmations[0]["confirmed"]
    assert stop.confirmations[0]["success_rate"] == 0.0
    stop._policy = ExpertPolicy                               # a policy that does match on those episodes
    assert not stop._on_step()                                # confirmed: training stops
    assert stop.confirmations[-1]["confirmed"] and stop.confirmations[-1]["success_rate"] == 1.0
