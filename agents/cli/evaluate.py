"""``bjadwa evaluate``: evaluate one or several policies over seeded episodes.

    bjadwa evaluate --policy expert --env bjadwa/Mixed-v0 --episodes 100 --seed 0 --out results/
    bjadwa evaluate --policy expert --policy classic --policy runs/ppo/model.zip --env bjadwa/Oncoming-v0

Prints the aggregate table; with ``--out`` also writes ``evaluation.csv``, ``evaluation.json`` and the
trajectory / speed-profile plots there. A ``.zip`` policy is a stable-baselines3 model (loading it runs
pickled code: only load files you trust).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--policy", action="append", default=None,
                        help="expert | classic | path/to/model.zip (repeat to compare; default expert)")
    parser.add_argument("--env", default="bjadwa/Oncoming-v0", help="env id (default bjadwa/Oncoming-v0)")
    parser.add_argument("--episodes", type=int, default=20, help="number of seeded episodes (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0)")
    parser.add_argument("--config", default=None, help="env config as JSON, e.g. '{\"dt\": 0.1}'")
    parser.add_argument("--out", default=None, help="folder for CSV, JSON and plots")
    parser.add_argument("--per-episode", action="store_true", help="also print every episode's row")


def run(args: argparse.Namespace) -> int:
    from agents.evaluation import compare

    if args.episodes < 1:
        raise ValueError(f"--episodes must be a positive integer, got {args.episodes}")
    config = None
    if args.config:
        try:
            config = json.loads(args.config)
        except json.JSONDecodeError as exc:
            raise ValueError(f"--config is not valid JSON: {exc}") from exc
    specs = args.policy or ["expert"]
    names: dict[str, str] = {}
    for spec in specs:
        name = Path(spec).stem if spec.endswith(".zip") else spec
        names[name if name not in names else f"{name}_{len(names)}"] = spec
    result = compare(names, args.env, n_episodes=args.episodes, seed=args.seed, config=config)
    print(result.table())
    if args.per_episode:
        from agents.evaluation import format_rows

        for name, rep in result.reports.items():
            print(f"\n{name}:\n{format_rows(rep.rows)}")
    if args.out:
        out = Path(args.out)
        result.to_csv(out / "evaluation.csv")
        result.to_json(out / "evaluation.json")
        files = result.plot(out)
        print(f"\nwrote {out / 'evaluation.csv'}, {out / 'evaluation.json'} and {len(files)} plots to {out}/")
    return 0
