"""Env throughput: steps per second per id on one process, random actions, with and without rendering.

    python benchmarks/env_throughput.py [--steps 20000] [--render-steps 1000]

Writes ``benchmarks/results/env_throughput.json``. Steps are counted through ``gym.make`` (with its
``TimeLimit``/``OrderEnforcing``/``PassiveEnvChecker`` wrappers), resets included (random actions end
episodes early, so resets are frequent: their mean cost is reported too). Numba kernels are compiled
(and the caches warmed) before timing.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import bjadwa_env  # noqa: E402


def run(env_id: str, steps: int, render: bool, seed: int = 0) -> dict[str, float]:
    env = gym.make(env_id, render_mode="rgb_array" if render else None)
    actions = np.random.default_rng(seed).uniform(-1, 1, (steps, 2)).astype(np.float32)
    env.reset(seed=seed)
    for a in actions[:200]:   # warm-up (compiles / loads numba caches, first world)
        _, _, te, tr, _ = env.step(a)
        if render:
            env.render()
        if te or tr:
            env.reset()
    env.reset(seed=seed)
    resets = 0
    reset_time = 0.0
    t0 = time.perf_counter()
    for a in actions:
        _, _, te, tr, _ = env.step(a)
        if render:
            env.render()
        if te or tr:
            r0 = time.perf_counter()
            env.reset()
            reset_time += time.perf_counter() - r0
            resets += 1
    wall = time.perf_counter() - t0
    u = env.unwrapped
    env.close()
    return {
        "steps": steps,
        "steps_per_s": steps / wall,
        "steps_per_s_excluding_resets": steps / max(wall - reset_time, 1e-9),
        "resets": resets,
        "reset_ms": 1e3 * reset_time / max(resets, 1),
        "movers": len(u.traffic),
        "lidar_beams": u.config.observation.lidar_beams,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--render-steps", type=int, default=1_000)
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "env_throughput.json")
    args = ap.parse_args()
    rows = []
    for env_id in bjadwa_env.ENV_IDS:
        for render in (False, True):
            r = run(env_id, args.render_steps if render else args.steps, render)
            r.update(id=env_id, render="rgb_array" if render else "none")
            rows.append(r)
            print(f"{env_id:22s} render={r['render']:9s} {r['steps_per_s']:9.0f} steps/s "
                  f"({r['steps_per_s_excluding_resets']:.0f} without resets; {r['resets']} resets, "
                  f"{r['reset_ms']:.2f} ms each; {r['movers']} movers, {r['lidar_beams']} beams)")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    meta = {"python": platform.python_version(), "machine": platform.machine(),
            "processor": platform.processor(),
            "cpus": os.cpu_count(), "gymnasium": gym.__version__}
    args.out.write_text(json.dumps({"meta": meta, "results": rows}, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
