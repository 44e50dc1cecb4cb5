"""A behaviour fingerprint: hashes of what the planners and policies do, to check that a
restructuring commit changes no result.

Records, per (scene, policy, seed), a SHA-256 of the episode's ego states, actions and outcome, and
per planning query a SHA-256 of each method's path with its expansion count and the post-processed
path. Run it before and after a change and compare::

    python benchmarks/fingerprint.py --out /tmp/before.json          # on the old commit
    python benchmarks/fingerprint.py --out /tmp/after.json --compare /tmp/before.json

(without ``--out``: ``benchmarks/scratch/fingerprint.json``; ``--record`` keeps the fingerprint of a
release in ``benchmarks/results/``, to compare later work against without checking the old commit
out). The file carries its provenance (the commit it fingerprints).

``--compare`` prints every entry that differs and exits with status 1 if any does. The default
(``--seeds 12``) drives the expert and the classic on Oncoming, Crossing and Mixed with their movers
and on static Mixed and GridMap; ``--seeds 200`` is the full check of a release.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks._common import add_record_argument, output_path, write_json  # noqa: E402

#: (label, env id, extra config)
SCENES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("Oncoming", "bjadwa/Oncoming-v0", {}),
    ("Crossing", "bjadwa/Crossing-v0", {}),
    ("Mixed", "bjadwa/Mixed-v0", {}),
    ("Mixed-static", "bjadwa/Mixed-v0", {"movers": 0}),
    ("GridMap-static", "bjadwa/GridMap-v0", {"movers": 0}),
)
POLICIES = ("expert", "classic")
PLAN_METHODS = ("astar", "bja_star", "bja_star_1", "bja_star_2", "theta_star")
#: Moving AI scenario files (under data/movingai) and how many of their longest queries to plan
PLAN_SCENARIOS = (("room/64room_005.map.scen", 6), ("street/Boston_0_256.map.scen", 6),
                  ("maze/maze512-32-9.map.scen", 2), ("mapf/random-32-32-20-random-1.scen", 6))


def _digest(*arrays: Any) -> str:
    h = hashlib.sha256()
    for a in arrays:
        if isinstance(a, str):
            h.update(a.encode())
        else:
            arr = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
            h.update(str(arr.shape).encode())
            h.update(arr.tobytes())
    return h.hexdigest()[:16]


def episode_fingerprints(seeds: int) -> dict[str, str]:
    from agents.evaluation import make_env, run_episode
    from agents.policies import resolve_policy

    out: dict[str, str] = {}
    for label, env_id, config in SCENES:
        env = make_env(env_id, config or None)
        for name in POLICIES:
            policy = resolve_policy(name, env)
            for seed in range(seeds):
                row, trace = run_episode(env, policy, seed, keep_trace=True)
                outcome = f"{row['success']}|{row['collision']}|{row['timeout']}|{row['steps']}"
                out[f"{label}/{name}/{seed}"] = _digest(trace.states, trace.actions, outcome)
        env.close()
    return out


def planning_fingerprints() -> dict[str, str]:
    from planners.api import plan
    from planners.grid import GridMap
    from planners.maps import BUILTIN_MAPS, builtin_endpoints, builtin_map
    from planners.movingai import load_scenarios, map_for_scenario, read_map
    from planners.smoothing import smooth_path

    queries: list[tuple[str, GridMap, tuple[int, int], tuple[int, int]]] = []
    for name in sorted(BUILTIN_MAPS):
        s, g = builtin_endpoints(name)
        queries.append((f"builtin/{name}", builtin_map(name), s, g))
    for rel, count in PLAN_SCENARIOS:
        scen = ROOT / "data" / "movingai" / rel
        if not scen.is_file():
            continue
        grid = GridMap.from_array(read_map(map_for_scenario(scen)))
        longest = sorted(load_scenarios(scen), key=lambda s: -s.optimal_length)[:count]
        queries += [(f"{rel}/{sc.line}", grid, sc.start, sc.goal) for sc in longest]
    out: dict[str, str] = {}
    for key, grid, s, g in queries:
        for method in PLAN_METHODS:
            r = plan(grid, s, g, method=method)
            parts: list[Any] = [r.path, np.array([r.expanded, r.generated, int(r.success)])]
            if method == "bja_star" and r.success:
                parts.append(smooth_path(grid, r.path, clearance=0.4).path)
            out[f"{key}/{method}"] = _digest(*parts)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=12, help="episodes per scene and policy")
    ap.add_argument("--part", choices=("all", "episodes", "planning"), default="all")
    ap.add_argument("--out", default=None, help="fingerprint JSON to write (default: see --record)")
    ap.add_argument("--compare", default=None, help="an earlier fingerprint JSON to compare with")
    add_record_argument(ap)
    args = ap.parse_args(argv)
    out = output_path("fingerprint.json", args.record, explicit=args.out)
    doc: dict[str, Any] = {"seeds": args.seeds, "part": args.part}
    if args.part in ("all", "planning"):
        doc["planning"] = planning_fingerprints()
    if args.part in ("all", "episodes"):
        doc["episodes"] = episode_fingerprints(args.seeds)
    write_json(out, doc)
    n = sum(len(doc.get(k, {})) for k in ("planning", "episodes"))
    print(f"wrote {n} fingerprints to {out}")
    if args.compare is None:
        return 0
    old = json.loads(Path(args.compare).read_text())
    differ = []
    for part in ("planning", "episodes"):
        a, b = old.get(part, {}), doc.get(part, {})
        for key in sorted(set(a) & set(b)):
            if a[key] != b[key]:
                differ.append(f"{part}/{key}")
        missing = sorted(set(a) ^ set(b))
        if missing and a and b:
            print(f"{part}: {len(missing)} entries only in one file (e.g. {missing[0]})")
    for key in differ:
        print(f"differs: {key}")
    print(f"{len(differ)} of {n} fingerprints differ")
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
