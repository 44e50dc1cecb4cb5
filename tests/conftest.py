"""Shared fixtures and paths for the test suite."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("MPLBACKEND", "Agg")

ROOT = Path(__file__).resolve().parents[1]
MOVINGAI = ROOT / "data" / "movingai"


@pytest.fixture(scope="session")
def movingai_dir() -> Path:
    return MOVINGAI
