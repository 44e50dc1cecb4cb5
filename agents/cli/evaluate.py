"""``bjadwa evaluate``: evaluate one or several policies over seeded episodes.

    bjadwa evaluate --policy expert --env bjadwa/Mixed-v0 --episodes 100 --seed 0 --out results/
    bjadwa evaluate --policy expert --policy classic --policy runs/ppo/model.zip --env bjadwa/Oncoming-v0

Prints the aggregate table; with ``--out`` also writes ``evaluation.csv``, ``evaluation.json`` and the
trajectory / speed-profile plots there. A ``.zip`` policy is a stable-baselines3 model (loading it runs
pickled code: only load files you trust).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.cli._common import check_env_id, check_non_negative, check_output_dir, check_positive, json_arg


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--policy", action="append", default=None,
                        help="expert | classic | path/to/model.zip (repeat to compare; default expert)")
    parser.add_argument("--env", default="bjadwa/Oncoming-v0", help="env id (default bjadwa/Oncoming-v0)")
    parser.add_argument("--episodes", type=int, default=20, help="number of seeded episodes (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0)")
    parser.add_argument("--config", default=None,
                        help="env config: JSON object (e.g. '{\"dt\": 0.1}') or path of a .json file")
    parser.add_argument("--out", default=None, help="folder for CSV, JSON and plots")
    parser.add_argument("--per-episode", action="store_true", help="also print every episode's row")
    parser.add_argument("--no-progress", action="store_true", help="no progress lines")
    parser.add_argument("--workers", type=int, default=None,
                        help="run the episodes as Ray tasks, K at once (the distributed extra)")
    parser.add_argument("--address", default=None,
                        help="with --workers: Ray cluster to join (default RAY_ADDRESS, else local)")


def run(args: argparse.Namespace) -> int:
    from agents.evaluation import compare

    check_positive(episodes=args.episodes)
    check_non_negative(seed=args.seed)
    check_env_id(args.env)
    config = json_arg(args.config, "config")
    out = check_output_dir(args.out, "--out") if args.out else None
    specs = args.policy or ["expert"]
    names: dict[str, str] = {}
    for spec in specs:
        name = Path(spec).stem if spec.endswith(".zip") else spec
        names[name if name not in names else f"{name}_{len(names)}"] = spec
    if args.workers is not None:
        from agents.distributed import check_workers, init_ray

        check_workers(args.workers)
        init_ray(args.address)
    result = compare(names, args.env, n_episodes=args.episodes, seed=args.seed, config=config,
                     progress=not args.no_progress, workers=args.workers)
    print(result.table())
    if args.per_episode:
        from agents.evaluation import format_rows

        for name, rep in result.reports.items():
            print(f"\n{name}:\n{format_rows(rep.rows)}")
    if out is not None:
        result.to_csv(out / "evaluation.csv")
        result.to_json(out / "evaluation.json")
        files = result.plot(out)
        print(f"\nwrote {out / 'evaluation.csv'}, {out / 'evaluation.json'} and {len(files)} plots to {out}/")
    return 0
