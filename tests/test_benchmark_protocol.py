"""The report protocol: ``agents.benchmark`` / ``bjadwa benchmark`` (scenarios, seeds, reference rows,
normalized score)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import agents
from agents import protocol as proto_mod
from agents.cli import main as cli_main
from agents.protocol import (
    PROTOCOLS,
    Protocol,
    generalization_goal,
    get_protocol,
    matrix_goals,
    normalized_score,
    reference_rows,
    scenario_config,
)


def test_the_v0_protocol_fixes_every_scenario_seed_and_count():
    p = get_protocol("bjadwa-v0")
    assert list(p.scenarios) == ["Oncoming", "Crossing", "Mixed", "GridMap"]
    assert p.seed == 50_000 and p.episodes >= 200
    assert p.scenarios["GridMap"] == ("bjadwa/GridMap-v0", {"maps": "test"})
    assert scenario_config(p, "Crossing", "conflict") == {"observation": {"type": "conflict"}}
    assert scenario_config(p, "GridMap", {"type": "dict", "movers": 3}) == {
        "maps": "test", "observation": {"type": "dict", "movers": 3}}
    assert p.scenarios["GridMap"][1] == {"maps": "test"}      # not changed by the merge


def test_unknown_protocol_scenario_or_observation_is_a_clear_error():
    with pytest.raises(ValueError, match="bjadwa-v0"):
        get_protocol("bjadwa-v9")
    with pytest.raises(ValueError, match="no scenario 'Highway'"):
        scenario_config(get_protocol(), "Highway")
    with pytest.raises(ValueError, match="observation"):
        scenario_config(get_protocol(), "Oncoming", 3)


def test_normalized_score_is_relative_to_the_expert():
    expert = {"success_rate": 0.8, "time_to_goal": 40.0}
    s = normalized_score({"success_rate": 0.6, "time_to_goal": 20.0}, expert)
    assert s == {"success_score": pytest.approx(75.0), "time_score": pytest.approx(200.0)}
    none = normalized_score({"success_rate": 0.0, "time_to_goal": math.nan}, expert)
    assert none["success_score"] == 0.0 and math.isnan(none["time_score"])


def _reference(tmp_path, seed, episodes, config=None):
    path = tmp_path / "rl.json"
    row = {"success_rate": 0.5, "time_to_goal": 10.0, "episodes": episodes}
    path.write_text(json.dumps({"compare": {"Oncoming": {
        "env_id": "bjadwa/Oncoming-v0", "config": config, "eval_seed": seed, "eval_episodes": episodes,
        "table": {"expert": row, "classic": {**row, "time_to_goal": None}}}}}))
    return path


def test_matrix_goals_need_bc_at_0_9_and_a_learned_policy_at_the_expert_and_faster():
    expert = {"success_rate": 0.9, "time_to_goal": 30.0}
    table = {"expert": expert, "classic": {"success_rate": 1.0, "time_to_goal": 10.0},
             "bc": {"success_rate": 0.81, "time_to_goal": 29.0},            # 90 % of the expert's success
             "ppo_bc": {"success_rate": 0.9, "time_to_goal": 30.0},         # as fast: not faster
             "ppo_scratch": {"success_rate": 0.95, "time_to_goal": 25.0},   # the one at the expert, faster
             "sac": {"success_rate": 0.8, "time_to_goal": 20.0}}            # faster but less successful
    g = matrix_goals(table)
    assert g["bc_success_score"] == pytest.approx(90.0) and g["bc_goal_met"]
    assert g["at_expert"] == ["ppo_scratch"] and g["learned_goal_met"]      # classic is no learned policy
    table["bc"] = {"success_rate": 0.8, "time_to_goal": 29.0}
    table["ppo_scratch"] = {"success_rate": 0.85, "time_to_goal": 25.0}
    g = matrix_goals(table)
    assert not g["bc_goal_met"] and g["at_expert"] == [] and not g["learned_goal_met"]
    with pytest.raises(ValueError, match="no 'expert' row"):
        matrix_goals({"bc": expert})


def test_generalization_goal_takes_the_best_learned_policy_on_the_test_maps():
    def row(train, test):
        return {"train": {"success_rate": train, "time_to_goal": 30.0},
                "test": {"success_rate": test, "time_to_goal": 30.0}}
    table = {"expert": row(1.0, 0.8), "classic": row(1.0, 1.0), "bc": row(0.9, 0.6), "ppo_bc": row(1.0, 0.74)}
    g = generalization_goal(table)
    assert g["best"] == "ppo_bc" and g["test_success_score"] == pytest.approx(92.5) and g["goal_met"]
    table["ppo_bc"] = row(1.0, 0.7)     # 87.5 % of the expert's test-map success
    assert not generalization_goal(table)["goal_met"]


def test_reference_rows_only_under_the_same_protocol(tmp_path):
    p = get_protocol()
    dict_obs = {"observation": {"type": "dict"}}
    ok = reference_rows(p, "Oncoming", _reference(tmp_path, p.seed, p.episodes, dict_obs))
    assert set(ok) == {"expert", "classic"} and math.isnan(ok["classic"]["time_to_goal"])
    assert reference_rows(p, "Oncoming", _reference(tmp_path, p.seed + 1, p.episodes)) == {}
    assert reference_rows(p, "Oncoming", _reference(tmp_path, p.seed, p.episodes, {"dt": 0.2})) == {}
    assert reference_rows(p, "Crossing", tmp_path / "missing.json") == {}


def test_quick_benchmark_scores_a_policy_object_against_the_expert_on_the_same_episodes():
    class Standing:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.array([-1.0, 0.0], dtype=np.float32), state

    result = agents.benchmark(Standing(), scenarios=["Oncoming"], quick=True, name="standing")
    r = result.scenarios["Oncoming"]
    assert r.episodes == get_protocol().quick_episodes and len(r.rows) == r.episodes
    assert [row["seed"] for row in r.rows] == [50_000, 50_001]
    assert r.aggregates["success_rate"] == 0.0 and r.aggregates["timeout_rate"] == 1.0
    assert r.expert_source == "evaluated on the same episodes" and r.reference["expert"]["success_rate"] > 0
    assert r.score["success_score"] == 0.0 and result.score["success_score"] == 0.0
    text = result.table()
    assert "standing (yours)" in text and "expert" in text and "bjadwa-v0 score" in text


def test_full_protocol_takes_the_expert_row_from_the_reference_file(tmp_path, monkeypatch):
    tiny = Protocol("tiny-v0", {"Oncoming": ("bjadwa/Oncoming-v0", {})}, seed=50_000, episodes=1)
    monkeypatch.setitem(PROTOCOLS, "tiny-v0", tiny)
    ref = _reference(tmp_path, 50_000, 1)
    result = agents.benchmark("expert", protocol="tiny-v0", reference=ref)
    r = result.scenarios["Oncoming"]
    assert r.expert_source == "reference file" and r.reference["expert"]["success_rate"] == 0.5
    assert r.score["success_score"] == pytest.approx(100 * r.aggregates["success_rate"] / 0.5)
    data = json.loads(result.to_json(tmp_path / "out.json").read_text())
    assert data["protocol"] == "tiny-v0" and data["scenarios"]["Oncoming"]["rows"][0]["seed"] == 50_000


def test_cli_benchmark_quick_writes_json(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert cli_main(["benchmark", "--policy", "expert", "--quick", "--scenarios", "Oncoming",
                     "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "expert (yours)" in text and "bjadwa-v0 score" in text
    data = json.loads(out.read_text())
    assert data["quick"] and data["score"]["success_score"] == pytest.approx(100.0)
    assert cli_main(["benchmark", "--policy", "nowhere.zip", "--quick"]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_agents_benchmark_is_the_function_even_after_importing_its_module():
    import agents.protocol  # noqa: F401

    assert agents.benchmark is proto_mod.benchmark and callable(agents.benchmark)
