"""The planning benchmark runs end to end (on the two smallest maps) and writes its JSON."""

from __future__ import annotations

import json
import runpy
from pathlib import Path

import pytest

from planners.api import METHODS

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "planning.py"


@pytest.fixture(scope="module")
def bench():
    return runpy.run_path(str(SCRIPT))


def test_benchmark_writes_rows_for_every_planner(bench, tmp_path, capsys):
    out = tmp_path / "planning.json"
    assert bench["main"](["--maps", "empty-8-8", "arena", "--per-map", "4", "--repeat", "1",
                          "--output", str(out)]) == 0
    report = json.loads(out.read_text())
    assert [m["map"] for m in report["maps"]] == ["arena", "empty-8-8"]
    for entry in report["maps"]:
        methods = [r["method"] for r in entry["rows"]]
        for name in ("astar", "bidirectional_astar", "floyd_astar", "theta_star", "dijkstra"):
            assert name in methods
        assert set(methods) - {"pyastar2d"} <= set(METHODS)
        for row in entry["rows"]:
            assert row["solved"] == row["queries"] == 4
            assert row.get("invalid_paths", 0) == 0
            assert row["median_time_ms"] > 0
        exact = [r for r in entry["rows"] if r["method"] in ("astar", "dijkstra") and not r["options"]]
        assert all(r["max_length_ratio"] == pytest.approx(1.0, abs=1e-6) for r in exact)
        opt = entry["optimality"]
        assert opt["scenarios"] == entry["scenarios_in_file"]
        assert opt["astar"]["max_abs_error"] < 1e-3 and opt["bidirectional_astar"]["max_abs_error"] < 1e-3
    assert any(g["goal"].startswith("A* max") for g in report["goals"])
    text = capsys.readouterr().out
    assert "| arena | A* (octile) |" in text


def test_unknown_map_filter_is_an_error(bench):
    with pytest.raises(ValueError, match="no map"):
        bench["map_suite"](["atlantis"])
