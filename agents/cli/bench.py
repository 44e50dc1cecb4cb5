"""``bjadwa bench NAME [ARGS...]``: run one of the scripts in the checkout's ``benchmarks/``.

Benchmarks live beside the packages in a source checkout (they are not installed with a wheel);
each writes its JSON to ``benchmarks/results/`` and prints a table.
"""

from __future__ import annotations

import argparse
import runpy
import sys
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parents[2] / "benchmarks"


def available() -> list[str]:
    if not BENCH_DIR.is_dir():
        return []
    return sorted(p.stem for p in BENCH_DIR.glob("*.py") if not p.name.startswith("_"))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", help="benchmark script in benchmarks/ (e.g. planning, env_throughput)")
    parser.add_argument("args", nargs=argparse.REMAINDER, help="arguments passed to the script")


def run(args: argparse.Namespace) -> int:
    names = available()
    if not names:
        raise ValueError(f"no benchmarks found: {BENCH_DIR} is missing (run from a source checkout)")
    if args.name not in names:
        raise ValueError(f"unknown benchmark {args.name!r}; choose one of {names}")
    script = BENCH_DIR / f"{args.name}.py"
    argv = sys.argv
    sys.argv = [str(script), *args.args]
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit as exc:
        return int(exc.code or 0)
    finally:
        sys.argv = argv
    return 0
