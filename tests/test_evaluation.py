"""evaluate / compare, the report's table/CSV/JSON/plots, policy specs, and the demo/evaluate CLI."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from agents import ClassicPolicy, ExpertPolicy, compare, evaluate
from agents.cli import main
from agents.evaluation import AGGREGATES, COLUMNS, episode_metrics
from agents.policies import resolve_policy

ENV = "bjadwa/Crossing-v0"


@pytest.fixture(scope="module")
def report():
    return evaluate("expert", ENV, n_episodes=2, seed=0)


def test_report_rows_and_aggregates(report):
    assert len(report.rows) == 2 and [r["seed"] for r in report.rows] == [0, 1]
    assert set(COLUMNS) <= set(report.rows[0])
    agg = report.aggregates()
    assert set(AGGREGATES) <= set(agg)
    assert agg["episodes"] == 2
    assert agg["success_rate"] == np.mean([r["success"] for r in report.rows])
    assert agg["at_fault_rate"] == np.mean([r["at_fault"] for r in report.rows])
    assert agg["collision_rate"] == np.mean([r["collision"] != "none" for r in report.rows])
    assert agg["timeout_rate"] == np.mean([r["timeout"] for r in report.rows])
    assert agg["min_clearance_worst"] == min(r["min_clearance"] for r in report.rows)
    assert agg["plan_ms"] > 0.0 and agg["distance"] > 0.0
    for r in report.rows:
        assert r["success"] + r["timeout"] + (r["collision"] != "none") == 1
        assert math.isnan(r["time_to_goal"]) != r["success"]


def test_report_is_reproducible(report):
    again = evaluate("expert", ENV, n_episodes=1, seed=1)
    keep = [c for c in COLUMNS if c != "plan_ms"]
    assert {k: again.rows[0][k] for k in keep} == {k: report.rows[1][k] for k in keep}


def test_table_csv_json_and_plots(report, tmp_path):
    text = report.table(per_episode=True)
    assert "expert" in text and "success" in text and "plan ms" in text
    rows = list(csv.DictReader(report.to_csv(tmp_path / "r.csv").open()))
    assert len(rows) == 2 and rows[0]["policy"] == "expert"
    data = json.loads(report.to_json(tmp_path / "r.json").read_text())
    assert data["aggregates"]["episodes"] == 2 and len(data["episodes"]) == 2
    files = report.plot(tmp_path / "plots")
    assert len(files) == 2
    for f in files:
        assert f.suffix == ".png" and f.stat().st_size > 5000


def test_compare_puts_policies_side_by_side(tmp_path):
    result = compare({"expert": "expert", "classic": ClassicPolicy}, ENV, n_episodes=1, seed=3)
    table = result.table()
    assert "expert" in table and "classic" in table
    assert [r["seed"] for r in result.reports["classic"].rows] == [3]
    rows = list(csv.DictReader(result.to_csv(tmp_path / "c.csv").open()))
    assert {r["policy"] for r in rows} == {"expert", "classic"}
    files = result.plot(tmp_path)
    assert any(f.name.startswith("compare_") for f in files)


def test_policy_specs():
    import gymnasium as gym

    env = gym.make(ENV)
    assert isinstance(resolve_policy("expert", env), ExpertPolicy)
    assert isinstance(resolve_policy("classic", env), ClassicPolicy)
    obj = ExpertPolicy(env)
    assert resolve_policy(obj, env) is obj
    assert isinstance(resolve_policy(ExpertPolicy, env), ExpertPolicy)      # a factory env -> policy
    with pytest.raises(ValueError, match="unknown policy 'greedy'"):
        resolve_policy("greedy", env)
    with pytest.raises(ValueError, match="does not exist"):
        resolve_policy("no/such/model.zip", env)
    with pytest.raises(ValueError, match="no predict"):
        resolve_policy(lambda e: 42, env)
    env.close()


@pytest.mark.parametrize("kwargs, match", [
    ({"n_episodes": -1}, "n_episodes"),
    ({"n_episodes": 0}, "n_episodes"),
    ({"seed": -3}, "seed"),
])
def test_bad_evaluation_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        evaluate("expert", ENV, **kwargs)


def test_unknown_env_id_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown env id 'bjadwa/Nowhere-v0'"):
        evaluate("expert", "bjadwa/Nowhere-v0", n_episodes=1)


def test_episode_metrics_of_a_known_trajectory():
    t = np.arange(51) * 0.1
    states = np.zeros((51, 5))
    states[:, 0] = 0.5 * t
    states[:, 3] = 0.5
    m = episode_metrics(states, 0.1)
    assert m["distance"] == pytest.approx(2.5)
    assert m["speed_mean"] == pytest.approx(0.5) and m["speed_std"] == pytest.approx(0.0)
    assert m["angular_velocity_std"] == pytest.approx(0.0) and m["jerk_rms"] == pytest.approx(0.0)
    states[:, 2] = 0.2 * t                          # constant yaw rate: still zero std
    assert episode_metrics(states, 0.1)["angular_velocity_std"] == pytest.approx(0.0, abs=1e-12)


def test_cli_evaluate_writes_outputs(tmp_path, capsys):
    assert main(["evaluate", "--policy", "expert", "--env", ENV, "--episodes", "1", "--out",
                 str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "expert" in out and "success" in out
    assert (tmp_path / "evaluation.csv").is_file() and (tmp_path / "evaluation.json").is_file()


@pytest.mark.parametrize("argv, message", [
    (["evaluate", "--policy", "bogus", "--env", ENV, "--episodes", "1"], "unknown policy 'bogus'"),
    (["evaluate", "--env", "bjadwa/Nowhere-v0", "--episodes", "1"], "unknown env id"),
    (["evaluate", "--env", ENV, "--episodes", "-2"], "--episodes must be >= 1"),
    (["demo", "--policy", "bogus"], "unknown policy 'bogus'"),
])
def test_cli_bad_input_is_a_clear_error(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_demo_saves_an_animation_and_plots(tmp_path, capsys):
    assert main(["demo", "--env", ENV, "--seed", "0", "--frame-every", "6", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "reached the goal" in out
    gifs = list(tmp_path.glob("*.gif"))
    pngs = list(tmp_path.glob("*.png"))
    assert len(gifs) == 1 and gifs[0].stat().st_size > 10_000
    from PIL import Image

    with Image.open(gifs[0]) as im:      # plays at render_fps / frame_every: 10 / 6 fps
        assert im.n_frames > 10 and abs(im.info["duration"] - 600) <= 10
    assert len(pngs) == 2
