"""``bjadwa demo``: run a policy (the expert by default) on a built-in scenario, save an animation
(GIF) and the paper-style plots, and print the episode's metrics.

    bjadwa demo                                   # expert on bjadwa/Oncoming-v0, seed 0 -> bjadwa_output/
    bjadwa demo --env bjadwa/Crossing-v0 --seed 3 --policy classic --out demo/

Needs only the base install (no torch/stable-baselines3 unless ``--policy`` is a ``.zip``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--env", default="bjadwa/Oncoming-v0", help="env id (default bjadwa/Oncoming-v0)")
    parser.add_argument("--seed", type=int, default=0, help="episode seed (default 0)")
    parser.add_argument("--policy", default="expert", help="expert | classic | path/to/model.zip")
    parser.add_argument("--out", default="bjadwa_output", help="output folder (default bjadwa_output/)")
    parser.add_argument("--frame-every", type=int, default=2, help="keep every n-th frame (default 2)")
    parser.add_argument("--no-gif", action="store_true", help="skip the animation")


def run(args: argparse.Namespace) -> int:
    import imageio.v2 as imageio
    import numpy as np

    from agents.evaluation import EvaluationReport, format_table, make_env, run_episode
    from agents.expert import PlannerPolicy
    from agents.policies import policy_label, resolve_policy

    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    if args.frame_every < 1:
        raise ValueError(f"--frame-every must be >= 1, got {args.frame_every}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    env = make_env(args.env, render_mode=None if args.no_gif else "rgb_array")
    policy = resolve_policy(args.policy, env)
    if isinstance(policy, PlannerPolicy):
        policy.show_rollouts = not args.no_gif
    frames: list[np.ndarray] = []
    count = [0]

    def grab(e) -> None:
        if not args.no_gif and count[0] % args.frame_every == 0:
            frames.append(e.render())
        count[0] += 1

    row, trace = run_episode(env, policy, args.seed, keep_trace=True, frame_hook=grab)
    env.close()
    name = policy_label(args.policy)
    report = EvaluationReport(name, args.env, [row], [trace] if trace else [])
    files = report.plot(out)
    if frames:
        fps = env.metadata.get("render_fps", 10) / args.frame_every
        gif = out / f"{name}_{args.env.replace('/', '_')}_seed{args.seed}.gif"
        imageio.mimsave(gif, frames, duration=1.0 / fps, loop=0)
        files.insert(0, gif)
    print(format_table({name: report.aggregates()}, title=f"{name} on {args.env}, seed {args.seed}"))
    outcome = "reached the goal" if row["success"] else (
        f"collision ({row['collision']})" if row["collision"] != "none" else "timed out")
    print(f"\n{outcome} after {row['steps']} steps; {time.perf_counter() - t0:.1f} s wall time")
    for f in files:
        print(f"wrote {f}")
    return 0
