"""Every ```python block of the README, CONTRIBUTING.md and the docs pages runs.

The blocks of one file run in order in one namespace (a page's later examples may use the names an
earlier one defined), in a scratch working directory that sees the repository's ``data/`` folder,
so that a renamed argument or a changed return value breaks the suite. Blocks that are not meant to
run (shell commands, output) are fenced as ``bash`` or ``text``. A page whose blocks need an optional
extra says so in a first line ``# requires: <module>`` (e.g. ``# requires: ray``): its blocks run where
that module is installed (CI's second venv has the ``distributed`` extra) and the page is skipped
elsewhere, with the reason.
"""

from __future__ import annotations

import importlib.util
import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC_FILES = sorted([ROOT / "README.md", ROOT / "CONTRIBUTING.md", *(ROOT / "docs").rglob("*.md")])
REQUIRES = re.compile(r"^# requires: ([\w.]+)\s*$", re.M)
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```\s*$", re.S | re.M)


def python_blocks(path: Path) -> list[tuple[int, str]]:
    """``(line, source)`` of each ```python block of ``path``."""
    text = path.read_text(encoding="utf-8")
    return [(text.count("\n", 0, m.start()) + 1, m.group(2))
            for m in FENCE.finditer(text) if m.group(1) == "python"]


def test_collector_finds_the_readme_examples() -> None:
    blocks = python_blocks(ROOT / "README.md")
    assert len(blocks) >= 4
    assert any("ExpertPolicy" in src for _, src in blocks)
    assert any("train(" in src for _, src in blocks)


def test_fences_are_labelled() -> None:
    """An unlabelled fence would be skipped silently: every block names its language."""
    for path in DOC_FILES:
        if not path.exists():
            continue
        text = path.read_text(encoding="utf-8")
        for m in FENCE.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            assert m.group(1), f"{path.relative_to(ROOT)}:{line}: a code fence without a language"


def _requires(path: Path) -> list[str]:
    return sorted({m for _, src in python_blocks(path) for m in REQUIRES.findall(src)})


def _page_param(path: Path) -> object:
    # pages that start Ray run in the worker of the other Ray tests (one local instance per process)
    marks = [pytest.mark.xdist_group("ray")] if "ray" in _requires(path) else []
    return pytest.param(path, marks=marks, id=str(path.relative_to(ROOT)))


@pytest.mark.parametrize("path", [_page_param(p) for p in DOC_FILES if p.exists() and python_blocks(p)])
def test_python_examples_run(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    missing = [m for m in _requires(path) if importlib.util.find_spec(m) is None]
    if missing:
        pytest.skip(f"{path.relative_to(ROOT)} needs {', '.join(missing)} (an optional extra)")
    (tmp_path / "data").symlink_to(ROOT / "data", target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict[str, object] = {"__name__": "__docs_example__"}
    for line, src in python_blocks(path):
        where = f"{path.relative_to(ROOT)}:{line}"
        try:
            exec(compile(src, where, "exec"), namespace)  # noqa: S102 - the repository's own docs
        except Exception as exc:  # name the block that failed
            raise AssertionError(
                f"the example at {where} failed: {exc!r} (every ```python block of the docs runs in "
                "the test suite, in a scratch folder that sees only data/: make it self-contained with "
                "a budget of seconds, or fence a command or an excerpt as ```bash / ```text)") from exc
    assert os.getcwd() == str(tmp_path)


def shell_commands(path: Path) -> list[tuple[int, list[str]]]:
    """``(line, argv)`` of each command in the ```bash blocks of ``path`` (comments dropped,
    continuation lines joined, ``[optional]`` brackets removed)."""
    import shlex

    text = path.read_text(encoding="utf-8")
    out = []
    for m in FENCE.finditer(text):
        if m.group(1) != "bash":
            continue
        first = text.count("\n", 0, m.start()) + 2
        joined, start = "", first
        for i, line in enumerate(m.group(2).splitlines()):
            if not joined:
                start = first + i
            joined += line.rstrip("\\").rstrip() + " " if line.rstrip().endswith("\\") else line
            if line.rstrip().endswith("\\"):
                continue
            argv = shlex.split(joined.replace("[", " ").replace("]", " "), comments=True)
            joined = ""
            if argv:
                out.append((start, argv))
    return out


def _commands(prefix: str) -> list[tuple[str, list[str]]]:
    return [(f"{p.relative_to(ROOT)}:{line}", argv) for p in DOC_FILES if p.exists()
            for line, argv in shell_commands(p) if argv[0] == prefix]


def test_documented_cli_commands_parse() -> None:
    """Every ``bjadwa ...`` command shown in the docs is accepted by the CLI's parser."""
    from agents.cli import build_parser

    commands = [(w, argv) for w, argv in _commands("bjadwa") if "COMMAND" not in argv]
    assert len(commands) >= 10
    parser = build_parser()
    for where, argv in commands:
        try:
            parser.parse_args(argv[1:])
        except SystemExit as exc:
            raise AssertionError(f"{where}: the CLI rejects {' '.join(argv)!r}") from exc


def test_documented_benchmark_commands_exist() -> None:
    """Every ``python benchmarks/NAME.py --flag`` shown in the docs names a script that has the flag."""
    commands = [(w, argv) for w, argv in _commands("python") if argv[1].startswith("benchmarks/")]
    assert len(commands) >= 8
    for where, argv in commands:
        script = ROOT / argv[1]
        assert script.exists(), f"{where}: no {argv[1]}"
        source = script.read_text(encoding="utf-8") + (ROOT / "benchmarks" / "_common.py").read_text()
        for flag in (a.split("=")[0] for a in argv[2:] if a.startswith("--")):
            assert f'"{flag}"' in source, f"{where}: {argv[1]} has no {flag} option"
