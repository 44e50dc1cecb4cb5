"""Scale-out on Ray: RLlib PPO env steps/s with 1 and 2 env runners against SB3 PPO (DummyVecEnv)
on the same env, and expert evaluation episodes serial against ``workers=2`` Ray tasks.

    python benchmarks/scaling.py [--part all|rl|episodes] [--episodes 200] [--rl-steps 10240] [--record]

Needs the ``distributed`` extra. Writes ``scaling.json`` into ``benchmarks/scratch/``, or with
``--record`` into ``benchmarks/results/`` (a part run alone keeps the other part of that file).

* **RL throughput.** The same PPO on both engines (2048 env steps per iteration, 10 epochs of
  256-step minibatches, two hidden layers of 128, tanh, separate policy and value networks): SB3
  with ``DummyVecEnv`` of 2 envs in one process (``agents.training.train``, one torch thread);
  RLlib on its current API stack (``agents.rllib.train_rllib``) with 1 and 2 EnvRunner actors of
  one env each and the Learner in this process. Steps/s = env steps sampled / wall time of the
  training loop (sampling and learning, which PPO alternates); RLlib's one-off build (actors,
  imports) is reported apart, as ``build_s``. RLlib's own sampling / learning timers of the last
  iteration give the share of each, from which the expected gain of more runners follows
  (Amdahl: the Learner's share does not shrink with runners). The env is stepped once before
  timing (``warm_up_s``), so that no engine is timed compiling its kernels.
* **Episodes.** ``evaluate("expert", env, n, seed=0)`` serially, then with ``workers=2``; the
  parallel wall time includes starting the Ray worker processes (Ray itself is started before
  timing: ``ray_init_s``). One untimed episode before (``warm_up_s``) compiles the numba kernels,
  or loads them from numba's disk cache, so that neither side is timed compiling. The rows are
  checked identical (all but ``plan_ms``).

The machine is shared: the 1-minute load average before and after each part is recorded.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks._common import add_record_argument, output_path, write_json  # noqa: E402


def _load() -> float:
    return os.getloadavg()[0]


def warm_up_env(env_id: str, steps: int = 50) -> float:
    """Step ``env_id`` once in this process so its numba kernels are compiled (and cached on disk for
    the Ray workers) before anything is timed; returns the seconds it took."""
    from agents.envs import make_env

    t0 = time.perf_counter()
    env = make_env(env_id)
    env.reset(seed=0)
    for _ in range(steps):
        env.step(env.action_space.sample())
    env.close()
    return time.perf_counter() - t0


def sb3_ppo(env_id: str, steps: int, seed: int) -> dict:
    from agents.training import train

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        train("ppo", env_id, steps, n_envs=2, seed=seed, log_dir=tmp, eval_freq=0, checkpoint_freq=0,
              vec_env="dummy", torch_threads=1, progress_bar=False, verbose=0)
        wall = time.perf_counter() - t0
    return {"engine": "sb3", "vec_env": "DummyVecEnv", "n_envs": 2, "env_steps": steps, "wall_s": wall,
            "env_steps_per_s": steps / wall}


def rllib_ppo(env_id: str, steps: int, runners: int, seed: int) -> dict:
    from agents.rllib import train_rllib

    with tempfile.TemporaryDirectory() as tmp:
        run = train_rllib(env_id, steps, num_env_runners=runners, seed=seed, log_dir=tmp,
                          checkpoint_every=10 ** 6, verbose=0)
    last = run["progress"][-1]
    sample, learn = last["sample_s"], last["learn_s"]
    return {"engine": "rllib", "num_env_runners": runners, "envs_per_runner": 1,
            "env_steps": run["env_steps"], "wall_s": run["train_s"], "build_s": run["build_s"],
            "env_steps_per_s": run["env_steps_per_s"], "iterations": last["iteration"],
            "sample_s_per_iteration": sample, "learn_s_per_iteration": learn,
            "learn_share": learn / (sample + learn) if sample + learn > 0 else math.nan}


def episodes(env_id: str, n: int, workers: int, seed: int) -> dict:
    from agents.distributed import init_ray
    from agents.evaluation import COLUMNS, evaluate

    t0 = time.perf_counter()      # one episode off the report seeds: compiles / loads the kernels
    evaluate("expert", env_id, 1, seed=seed + n, keep_traces=0, progress=False)
    warm_up_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    serial = evaluate("expert", env_id, n, seed=seed, keep_traces=0)
    serial_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    init_ray()
    ray_init_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    parallel = evaluate("expert", env_id, n, seed=seed, keep_traces=0, workers=workers)
    parallel_s = time.perf_counter() - t0
    keep = [c for c in COLUMNS if c != "plan_ms"]

    def same(a, b) -> bool:
        return all((a[c] == b[c]) or (isinstance(a[c], float) and math.isnan(a[c]) and math.isnan(b[c]))
                   for c in keep)

    identical = all(same(a, b) for a, b in zip(serial.rows, parallel.rows, strict=True))
    episode_steps = [int(r["steps"]) for r in serial.rows]
    return {"env_id": env_id, "episodes": n, "seed": seed, "workers": workers,
            "env_steps": int(sum(episode_steps)), "episode_steps": episode_steps,
            "warm_up_s": warm_up_s, "serial_s": serial_s, "parallel_s": parallel_s, "ray_init_s": ray_init_s,
            "speedup": serial_s / parallel_s, "rows_identical": identical,
            "success_rate": serial.aggregates()["success_rate"]}


def expected_speedup(episode_steps: list[int], workers: int, serial_s: float, startup_s: float) -> float:
    """Expected speed-up of ``workers`` over serial for these episodes: the chunks of
    :func:`agents.distributed.chunks` handed, in order, to whichever worker is free first (as
    ``map_chunks`` does), each chunk costing its share of the serial time by env steps, plus each
    worker's start-up. The longest worker's total is the parallel wall time."""
    import heapq

    from agents.distributed import chunks

    per_step = serial_s / max(1, sum(episode_steps))
    free_at = [startup_s] * workers
    for start, count in chunks(len(episode_steps), workers):
        t = heapq.heappop(free_at)
        heapq.heappush(free_at, t + per_step * sum(episode_steps[start:start + count]))
    return serial_s / max(free_at)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--part", choices=("all", "rl", "episodes"), default="all")
    parser.add_argument("--env", default="bjadwa/Mixed-v0", help="env of the evaluation episodes")
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rl-env", default="bjadwa/Oncoming-v0")
    parser.add_argument("--rl-steps", type=int, default=5 * 2048)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="output JSON (default: see --record)")
    add_record_argument(parser)
    args = parser.parse_args(argv)

    import ray

    from agents.distributed import init_ray

    out = output_path("scaling.json", args.record, explicit=args.out)
    data = json.loads(out.read_text()) if out.is_file() else {}
    data.pop("provenance", None)
    data["meta"] = {"python": platform.python_version(), "cpus": os.cpu_count(), "ray": ray.__version__,
                    "gymnasium": __import__("gymnasium").__version__,
                    "torch": __import__("torch").__version__,
                    "note": "shared 2-core machine; load_1min_* are the 1-minute load averages around "
                            "each part (above 2 means other jobs competed for the cores)"}
    if args.part in ("all", "rl"):
        init_ray()
        warm_up_s = warm_up_env(args.rl_env)
        load0 = _load()
        rows = [sb3_ppo(args.rl_env, args.rl_steps, args.seed)]
        for runners in (1, 2):
            rows.append(rllib_ppo(args.rl_env, args.rl_steps, runners, args.seed))
            print(json.dumps(rows[-1]), flush=True)
        sb3 = rows[0]["env_steps_per_s"]
        r1, r2 = rows[1]["env_steps_per_s"], rows[2]["env_steps_per_s"]
        learn_share = rows[2]["learn_share"]
        data["rl"] = {
            "env_id": args.rl_env, "seed": args.seed, "rows": rows,
            "rllib_2_runners_over_1": r2 / r1, "rllib_2_runners_over_sb3": r2 / sb3,
            "goal_rllib_2_runners_over_sb3": 0.5, "goal_met": r2 / sb3 >= 0.5,
            # Amdahl with the Learner's share fixed: K runners split only the sampling share
            "expected_speedup_vs_2_runners": {str(k): 1.0 / (learn_share + (1.0 - learn_share) * 2 / k)
                                              for k in (4, 8, 16, 32)},
            "warm_up_s": warm_up_s, "load_1min_before": load0, "load_1min_after": _load(),
        }
        print(json.dumps(data["rl"], indent=1), flush=True)
    if args.part in ("all", "episodes"):
        load0 = _load()
        row = episodes(args.env, args.episodes, args.workers, args.seed)
        # per-worker start-up (process, imports, numba caches) as the excess over a perfect split
        overhead = max(0.0, row["parallel_s"] - row["serial_s"] / args.workers)
        row["startup_overhead_s"] = overhead
        row["expected_speedup"] = {str(k): expected_speedup(row["episode_steps"], k, row["serial_s"],
                                                            overhead) for k in (4, 8, 16, 32)}
        data["episodes"] = row | {"goal_speedup": 1.7, "goal_met": row["speedup"] >= 1.7,
                                  "load_1min_before": load0, "load_1min_after": _load()}
        print(json.dumps(data["episodes"], indent=1), flush=True)
    ray.shutdown()
    write_json(out, data)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
