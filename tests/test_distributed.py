"""Episodes as Ray tasks (``workers=K``): the same rows, in the same order, as the serial run.

Needs the ``distributed`` extra (Ray); skipped where it is not installed. All tests here share one
local Ray instance (one xdist group) and shut it down at the end.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

ray = pytest.importorskip("ray")

from agents import ClassicPolicy, ExpertPolicy, collect_demonstrations, compare, evaluate  # noqa: E402
from agents.distributed import chunks, init_ray  # noqa: E402
from agents.evaluation import COLUMNS, make_env  # noqa: E402

pytestmark = pytest.mark.xdist_group("ray")

ENV = "bjadwa/Crossing-v0"
#: the wall-clock column: the only one allowed to differ between runs
TIMED = {"plan_ms"}


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    init_ray(num_cpus=2)
    yield
    ray.shutdown()


def _same_rows(a: list[dict], b: list[dict]) -> None:
    assert [r["seed"] for r in a] == [r["seed"] for r in b]
    for ra, rb in zip(a, b, strict=True):
        for c in COLUMNS:
            if c in TIMED:
                continue
            va, vb = ra[c], rb[c]
            assert (math.isnan(va) and math.isnan(vb)) if isinstance(va, float) and math.isnan(va) \
                else va == vb, (ra["seed"], c, va, vb)


def test_chunks_cover_the_episodes_in_order():
    for n in (1, 2, 7, 40):
        for k in (1, 2, 3):
            cs = chunks(n, k)
            assert [s for s, _ in cs] == sorted(s for s, _ in cs)
            assert sum(c for _, c in cs) == n and all(c > 0 for _, c in cs)
            assert [i for s, c in cs for i in range(s, s + c)] == list(range(n))
            counts = [c for _, c in cs]
            assert counts == sorted(counts, reverse=True) and counts[-1] == 1   # guided: shrinking to 1
    assert chunks(200, 2)[0] == (0, 50) and len(chunks(200, 2)) < 40


def test_evaluate_parallel_equals_serial():
    serial = evaluate("expert", ENV, n_episodes=5, seed=11, keep_traces=2)
    parallel = evaluate("expert", ENV, n_episodes=5, seed=11, keep_traces=2, workers=2)
    _same_rows(serial.rows, parallel.rows)
    assert [t.seed for t in parallel.traces] == [11, 12]
    for ts, tp in zip(serial.traces, parallel.traces, strict=True):
        np.testing.assert_array_equal(ts.states, tp.states)
        np.testing.assert_array_equal(ts.actions, tp.actions)
    assert serial.aggregates().keys() == parallel.aggregates().keys()


def test_compare_parallel_equals_serial():
    policies = {"expert": "expert", "classic": ClassicPolicy}
    serial = compare(policies, ENV, n_episodes=3, seed=4)
    parallel = compare(policies, ENV, n_episodes=3, seed=4, workers=2)
    assert list(parallel.reports) == ["expert", "classic"]
    for name in policies:
        _same_rows(serial.reports[name].rows, parallel.reports[name].rows)


def test_collect_demonstrations_parallel_equals_serial():
    kwargs = {"seed": 5, "action_noise": 0.2}  # DART noise: a generator per episode
    serial = collect_demonstrations(ENV, 4, **kwargs)
    parallel = collect_demonstrations(ENV, 4, workers=3, **kwargs)
    for name in ("actions", "rewards", "episode_starts", "returns", "successes", "seeds", "collisions"):
        np.testing.assert_array_equal(getattr(serial, name), getattr(parallel, name), err_msg=name)
    np.testing.assert_array_equal(serial.observations, parallel.observations)
    assert parallel.meta["policy"] == serial.meta["policy"] == "ExpertPolicy"


def test_dagger_parallel_equals_serial():
    pytest.importorskip("stable_baselines3")
    from agents import dagger

    kwargs = {"rounds": 1, "seed": 20, "epochs": 2, "keep": "best", "select_episodes": 2,
              "select_seed": 900}
    m_serial, d_serial = dagger(ENV, 4, **kwargs)
    m_parallel, d_parallel = dagger(ENV, 4, workers=2, **kwargs)
    np.testing.assert_array_equal(d_serial.actions, d_parallel.actions)
    np.testing.assert_array_equal(d_serial.observations, d_parallel.observations)
    np.testing.assert_array_equal(d_serial.seeds, d_parallel.seeds)
    assert m_serial.bc_history["rounds"] == m_parallel.bc_history["rounds"]
    assert m_serial.bc_history["selected"] == m_parallel.bc_history["selected"]


def test_planner_instances_are_refused_and_workers_checked():
    env = make_env(ENV)
    try:
        with pytest.raises(ValueError, match="rebuilds"):
            evaluate(ExpertPolicy(env), ENV, n_episodes=2, workers=2)
    finally:
        env.close()
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="workers"):
            evaluate("expert", ENV, n_episodes=2, workers=bad)


def test_unreachable_address_fails_fast_naming_it():
    # a fresh process: this one already has a Ray instance, which init_ray would reuse
    argv = ["evaluate", "--workers", "2", "--address", "127.0.0.1:9", "--episodes", "1"]
    code = f"from agents.cli import main; raise SystemExit(main({argv!r}))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600,
                         env={k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"})
    assert out.returncode == 2, out.stderr
    assert "127.0.0.1:9" in out.stderr and "Traceback" not in out.stderr
