"""Shared by the ``build_*.py`` scripts: turn a list of ``("md" | "code", source)`` cells into a
notebook with cleared outputs and stable cell ids (rebuilding gives the same file)."""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook


def build_notebook(cells: list[tuple[str, str]]) -> nbformat.NotebookNode:
    nb = new_notebook()
    nb.cells = [new_markdown_cell(src) if kind == "md" else new_code_cell(src) for kind, src in cells]
    for i, cell in enumerate(nb.cells):
        cell.id = f"cell-{i:02d}"
    nb.metadata["kernelspec"] = {"display_name": "Python 3", "language": "python", "name": "python3"}
    nb.metadata["language_info"] = {"name": "python"}
    return nb


def write_notebook(cells: list[tuple[str, str]], out: Path) -> None:
    nbformat.write(build_notebook(cells), out)
    print(f"wrote {out}")
