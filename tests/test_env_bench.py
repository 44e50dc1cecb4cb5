"""Smoke run of benchmarks/env_throughput.py at a tiny size (no timing is asserted)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_throughput_benchmark_runs(tmp_path):
    spec = importlib.util.spec_from_file_location("env_throughput", ROOT / "benchmarks" / "env_throughput.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    row = bench.run("bjadwa/Mixed-v0", 50, render=True)
    assert row["steps"] == 50 and row["movers"] == 10 and row["lidar_beams"] == 32
    prof = bench.profile(n=3)
    assert set(prof) >= {"env.step (gym.make wrappers)", "lidar, numba (32 beams)", "render rgb_array"}
    rows = [dict(row, id=i, render=r) for i in bench.bjadwa_env.ENV_IDS for r in ("none", "rgb_array")]
    assert bench.markdown(rows, prof).count("| `bjadwa/") == 4
