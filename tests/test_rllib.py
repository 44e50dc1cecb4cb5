"""``bjadwa train --engine rllib``: one PPO iteration on RLlib's current API stack with a local Ray,
its checkpoint evaluated beside the expert (CLI and ``compare``), and the bad-input paths.

Needs the ``distributed`` extra; skipped where it is not installed (see tests/test_extra_missing.py
for the messages without it).
"""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

ray = pytest.importorskip("ray")
pytest.importorskip("ray.rllib")

from agents import compare, evaluate  # noqa: E402
from agents.cli import main  # noqa: E402
from agents.distributed import init_ray  # noqa: E402
from agents.evaluation import COLUMNS, make_env  # noqa: E402
from agents.rllib import RUN_FILE, WEIGHTS_FILE, load_rllib_policy  # noqa: E402

pytestmark = pytest.mark.xdist_group("ray")

ENV = "bjadwa/Oncoming-v0"
STEPS = 256


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    init_ray(num_cpus=2)
    log_dir = tmp_path_factory.mktemp("rllib") / "ppo"
    rc = main(["train", "--engine", "rllib", "--algo", "ppo", "--env", ENV, "--timesteps", str(STEPS),
               "--num-env-runners", "1", "--seed", "3", "--log-dir", str(log_dir)])
    assert rc == 0
    yield log_dir
    ray.shutdown()


def test_one_iteration_writes_an_rllib_checkpoint(run_dir):
    run = json.loads((run_dir / RUN_FILE).read_text())
    assert run["engine"] == "rllib" and run["env_id"] == ENV and run["seed"] == 3
    assert run["num_env_runners"] == 1 and run["env_steps"] >= STEPS
    ckpt = run_dir / run["checkpoint"]
    # RLlib's own Algorithm checkpoint (resumable with Algorithm.from_checkpoint) and our weights
    assert (ckpt / "rllib_checkpoint.json").is_file() and (ckpt / "learner_group").is_dir()
    assert (ckpt / WEIGHTS_FILE).is_file()
    rows = list(csv.DictReader((run_dir / "progress.csv").open()))
    assert len(rows) == 1 and int(rows[0]["env_steps"]) == run["env_steps"]


def test_policy_acts_like_the_rllib_module(run_dir):
    """The policy rebuilt from JSON + npz gives the checkpointed RLModule's own deterministic action."""
    import torch
    from ray.rllib.core.rl_module.rl_module import RLModule

    run = json.loads((run_dir / RUN_FILE).read_text())
    ckpt = run_dir / run["checkpoint"]
    reference = RLModule.from_checkpoint(
        str(ckpt / "learner_group" / "learner" / "rl_module" / "default_policy"))
    env = make_env(ENV)
    policy = load_rllib_policy(run_dir, env)
    obs, _ = env.reset(seed=0)
    observations = [obs] + [env.step(env.action_space.sample())[0] for _ in range(5)]
    env.close()
    for o in observations:
        out = reference.forward_inference({"obs": torch.as_tensor(o[None], dtype=torch.float32)})
        mean = out["action_dist_inputs"][0, :2].numpy()  # the Gaussian's mean, then log-stds
        np.testing.assert_allclose(policy.predict(o)[0], np.clip(mean, -1.0, 1.0), rtol=0, atol=1e-6)


def test_same_seed_gives_the_same_weights(run_dir, tmp_path):
    """Within one machine, a second run with the same seed and settings ends with the same weights,
    bit for bit (what docs/distributed.md's reproducibility section promises)."""
    again = tmp_path / "again"
    rc = main(["train", "--engine", "rllib", "--algo", "ppo", "--env", ENV, "--timesteps", str(STEPS),
               "--num-env-runners", "1", "--seed", "3", "--log-dir", str(again)])
    assert rc == 0
    first = json.loads((run_dir / RUN_FILE).read_text())
    second = json.loads((again / RUN_FILE).read_text())
    a = np.load(run_dir / first["checkpoint"] / WEIGHTS_FILE)
    b = np.load(again / second["checkpoint"] / WEIGHTS_FILE)
    assert sorted(a.files) == sorted(b.files) and a.files
    for name in a.files:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def test_checkpoint_in_the_comparison_table(run_dir, capsys):
    result = compare({"rllib": str(run_dir), "expert": "expert"}, ENV, n_episodes=1, seed=7)
    assert list(result.reports) == ["rllib", "expert"]
    assert result.reports["rllib"].rows[0]["steps"] > 0
    assert main(["evaluate", "--policy", str(run_dir), "--policy", "expert", "--env", ENV,
                 "--episodes", "1", "--seed", "7"]) == 0
    table = capsys.readouterr().out
    assert str(run_dir) in table and "expert" in table


def test_checkpoint_parallel_evaluation_equals_serial(run_dir):
    serial = evaluate(str(run_dir), ENV, n_episodes=2, seed=2)
    parallel = evaluate(str(run_dir), ENV, n_episodes=2, seed=2, workers=2)
    keep = [c for c in COLUMNS if c != "plan_ms"]  # the wall-clock column aside

    def cells(rows):  # NaN (time_to_goal of an episode that missed the goal) compared as a value
        return [["nan" if isinstance(r[k], float) and math.isnan(r[k]) else r[k] for k in keep] for r in rows]

    assert cells(serial.rows) == cells(parallel.rows)


@pytest.mark.parametrize(("argv", "message"), [
    (["--algo", "sac"], "unknown algo 'sac'"),
    (["--env", "bjadwa/Nope-v0"], "unknown env id"),
    (["--num-env-runners", "-1"], "num_env_runners"),
])
def test_bad_rllib_arguments_exit_2(argv, message, capsys, tmp_path):
    base = ["train", "--engine", "rllib", "--timesteps", "64", "--log-dir", str(tmp_path)]
    assert main(base + argv) == 2
    assert message in capsys.readouterr().err


def test_folder_that_is_no_run_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="not an RLlib run"):
        evaluate(str(tmp_path), ENV, n_episodes=1)


def test_train_unreachable_address_fails_naming_it(tmp_path):
    argv = ["train", "--engine", "rllib", "--timesteps", "64", "--address", "127.0.0.1:9",
            "--log-dir", str(tmp_path)]
    code = f"from agents.cli import main; raise SystemExit(main({argv!r}))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600,
                         env={k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"})
    assert out.returncode == 2, out.stderr
    assert "127.0.0.1:9" in out.stderr and "Traceback" not in out.stderr
