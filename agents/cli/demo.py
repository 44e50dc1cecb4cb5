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
    parser.add_argument("--no-progress", action="store_true", help="no progress lines")


def save_gif(path: Path, frames: list, fps: float) -> Path:
    """An animated GIF playing at ``fps`` frames per second, looping (Pillow's ``duration`` is the
    per-frame delay in milliseconds, rounded to the GIF's 10 ms ticks by the format)."""
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000.0 / fps), loop=0)
    return path


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from agents.cli._common import check_env_id, check_non_negative, check_output_dir, check_positive
    from agents.evaluation import EvaluationReport, format_table, make_env, run_episode
    from agents.expert import PlannerPolicy
    from agents.policies import policy_label, resolve_policy
    from agents.progress import Progress, compile_progress

    check_non_negative(seed=args.seed)
    check_positive(frame_every=args.frame_every)
    check_env_id(args.env)
    out = check_output_dir(args.out, "--out")
    t0 = time.perf_counter()
    env = make_env(args.env, render_mode=None if args.no_gif else "rgb_array")
    policy = resolve_policy(args.policy, env)
    if isinstance(policy, PlannerPolicy):
        policy.show_rollouts = not args.no_gif
    frames: list[np.ndarray] = []
    count = [0]
    limit = getattr(env.spec, "max_episode_steps", None) or 0
    bar = Progress(limit, f"{policy_label(args.policy)} on {args.env}", unit="steps",
                   enabled=not args.no_progress)

    def grab(e) -> None:
        if not args.no_gif and count[0] % args.frame_every == 0:
            frames.append(e.render())
        if count[0]:
            bar.update(1)
        count[0] += 1

    with compile_progress(not args.no_progress), bar:
        row, trace = run_episode(env, policy, args.seed, keep_trace=True, frame_hook=grab)
    env.close()
    out.mkdir(parents=True, exist_ok=True)
    name = policy_label(args.policy)
    report = EvaluationReport(name, args.env, [row], [trace] if trace else [])
    files = report.plot(out)
    if frames:
        fps = env.metadata.get("render_fps", 10) / args.frame_every
        gif = out / f"{name}_{args.env.replace('/', '_')}_seed{args.seed}.gif"
        files.insert(0, save_gif(gif, frames, fps))
    print(format_table({name: report.aggregates()}, title=f"{name} on {args.env}, seed {args.seed}"))
    outcome = "reached the goal" if row["success"] else (
        f"collision ({row['collision']})" if row["collision"] != "none" else "timed out")
    print(f"\n{outcome} after {row['steps']} steps; {time.perf_counter() - t0:.1f} s wall time")
    for f in files:
        print(f"wrote {f}")
    return 0
