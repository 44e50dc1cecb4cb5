"""The documentation's promises: a short README, classic-control env docstrings, generated pages
that render every results file and every config key, and the one-way package dependencies."""

from __future__ import annotations

import ast
import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_scripts"))

import envpages  # noqa: E402
import results  # noqa: E402

import bjadwa_env  # noqa: E402
from bjadwa_env.config import describe  # noqa: E402


def test_readme_is_short() -> None:
    assert (ROOT / "README.md").stat().st_size <= 12_000


@pytest.mark.parametrize("env_id", list(bjadwa_env.ENV_IDS))
def test_env_docstring_has_the_classic_control_sections(env_id: str) -> None:
    cls = envpages.env_class(bjadwa_env.ENV_IDS[env_id][0])
    assert envpages.docstring_sections(cls) == list(envpages.SECTIONS), cls.__qualname__


@pytest.mark.parametrize("env_id", list(bjadwa_env.ENV_IDS))
def test_env_page_lists_every_config_key(env_id: str) -> None:
    entry, steps = bjadwa_env.ENV_IDS[env_id]
    cls = envpages.env_class(entry)
    page = envpages.env_page(env_id, entry, steps)
    keys = [key for key, _, _ in describe(cls.config_class)]
    assert len(keys) > 20
    for key in keys:
        assert f"| `{key}` |" in page, key
    assert f"{steps} steps" in page and "## Episode End" in page


def test_env_page_shows_the_real_defaults() -> None:
    """Defaults come from the env's own default_config (what gym.make uses), e.g. Mixed's reverse gear."""
    cls = envpages.env_class(bjadwa_env.ENV_IDS["bjadwa/Mixed-v0"][0])
    rows = {key: default for key, default, _ in envpages.config_rows(cls)}
    assert rows["vehicle.min_speed"] == cls.default_config()["vehicle"]["min_speed"] < 0


def test_first_frame_is_a_png() -> None:
    assert envpages.first_frame_png("bjadwa/Crossing-v0").startswith(b"\x89PNG\r\n\x1a\n")


RESULT_FILES = sorted((ROOT / "benchmarks" / "results").glob("*.json"))


@pytest.mark.parametrize("path", RESULT_FILES, ids=lambda p: p.name)
def test_every_results_file_renders(path: Path) -> None:
    title, text = results.render_file(path)
    assert text.startswith(f"# {title}") and f"benchmarks/results/{path.name}" in text
    assert re.search(r"^\|.*\|$", text, re.M), "no table rendered"
    assert "Traceback" not in text


def test_results_numbers_come_from_the_file(tmp_path: Path) -> None:
    """Change a number in a results file and the page changes with it."""
    src = ROOT / "benchmarks" / "results" / "dwa.json"
    data = json.loads(src.read_text())
    data["results"][0]["median_ms"] = 123.456
    path = tmp_path / "dwa.json"
    path.write_text(json.dumps(data))
    assert "123.456" in results.render_file(path)[1]
    assert "123.456" not in results.render_file(src)[1]


def test_results_renderer_tolerates_missing_fields(tmp_path: Path) -> None:
    path = tmp_path / "evaluation.json"
    expert = {"aggregates": {"success_rate": 0.5}}
    path.write_text(json.dumps({"envs": {"bjadwa/Mixed-v0": {"expert": expert}}}))
    text = results.render_file(path)[1]
    assert "50.0 %" in text


def test_results_index_links_every_file() -> None:
    pages = results.results_pages(ROOT / "benchmarks" / "results")
    for path in RESULT_FILES:
        assert f"results/{path.stem}.md" in pages
        assert f"({path.stem}.md)" in pages["results/index.md"]


# ------------------------------------------------------------------ one-way dependencies
FORBIDDEN = {
    "planners": {"gymnasium", "pymunk", "bjadwa_env", "agents", "torch", "stable_baselines3"},
    "bjadwa_env": {"agents", "torch", "stable_baselines3"},
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_dependencies_point_one_way(package: str) -> None:
    bad = {str(p.relative_to(ROOT)): sorted(_imports(p) & FORBIDDEN[package])
           for p in (ROOT / package).rglob("*.py")}
    assert not {k: v for k, v in bad.items() if v}


def test_an_unknown_results_file_gets_a_generic_page(tmp_path: Path) -> None:
    path = tmp_path / "new_benchmark.json"
    path.write_text(json.dumps({"provenance": {"git_commit": "abc123"},
                                "table": {"expert": {"success": 0.75}, "bc": {"success": 0.5}},
                                "rows": [{"map": "m", "ms": 1.5}, {"map": "n", "ms": 2.5}]}))
    title, text = results.render_file(path)
    assert title == "New benchmark" and "abc123" in text
    assert "| expert | 0.75 |" in text and "| n | 2.5 |" in text


def test_sweep_page_states_the_choice_and_the_defaults(tmp_path: Path) -> None:
    """A sweep page names the choice, the current defaults and whether the sweep picks them, and
    flags a file recorded before the sweep tuned off the report set."""
    per_map = {"Boston_0_256": {"family": "street", "scenarios": 50, "nodes_vs_astar": 0.4321,
                                "length": 0.9876, "max_length": 1.0}}

    def row(weight: float) -> dict:
        return {"options": {"weight": weight}, "maps": per_map, "feasible": True,
                "worst_halving_nodes": 0.4321, "worst_length": 0.9876}

    doc = {"grid": {"weight": [1.5]}, "fixed": {}, "per_map": 50, "best": row(1.5),
           "best_held_out": row(1.5), "defaults": row(2.0), "defaults_held_out": row(2.0),
           "defaults_chosen": False, "sets": {"tune": "ranks 50-99", "held_out": "ranks 0-49"},
           "rows": [row(1.5)]}
    path = tmp_path / "bja_star_sweep.json"
    path.write_text(json.dumps(doc))
    text = results.render_file(path)[1]
    assert "`weight=1.5`" in text and "`weight=2.0`" in text and "0.432 / 0.432" in text
    assert "over every configuration of its grid**: **no**" in text and "Recorded before" not in text
    del doc["sets"]
    path.write_text(json.dumps(doc))
    assert "Recorded before the sweep tuned off the report set" in results.render_file(path)[1]
