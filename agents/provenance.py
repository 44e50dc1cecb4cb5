"""Where a result came from: the git commit, the versions of the packages that shape it, the CPU.

:func:`provenance` is recorded in every results JSON (``benchmarks/``) and every training run's
``run.json``, so a number can be traced to the code and the machine that produced it. Versions
are read from the installed distributions' metadata (no package is imported for it), ``None``
for one that is not installed; the commit is ``None`` outside a git checkout. See
``docs/reproducibility.md`` for what "reproducible bit for bit" promises and under which
conditions.
"""

from __future__ import annotations

import os
import platform
import subprocess
import time
from importlib import metadata
from pathlib import Path
from typing import Any

#: the distributions whose versions every result records
PACKAGES = ("numpy", "numba", "scipy", "torch", "stable-baselines3", "gymnasium", "pymunk")
ROOT = Path(__file__).resolve().parents[1]


def package_version(name: str) -> str | None:
    """The installed version of distribution ``name``, or ``None``."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, timeout=10,
                             check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def git_commit() -> tuple[str | None, bool | None]:
    """``(commit hash, dirty)`` of the checkout this package runs from; ``(None, None)`` outside
    a git checkout. ``dirty``: tracked files differ from the commit, the results files themselves
    (``benchmarks/results/``, which a benchmark run rewrites) aside."""
    commit = _git("rev-parse", "HEAD")
    if not commit:
        return None, None
    status = _git("status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)benchmarks/results")
    return commit, (None if status is None else bool(status))


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo`` on Linux, else ``platform.processor()``)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def provenance() -> dict[str, Any]:
    """The record of where a result came from (a JSON-ready dict): ``git_commit``, ``git_dirty``,
    ``date_utc``, ``python``, one key per :data:`PACKAGES` entry (``stable-baselines3`` as
    ``stable_baselines3``), ``cpu_model``, ``cpu_count``, ``platform``."""
    commit, dirty = git_commit()
    out: dict[str, Any] = {
        "git_commit": commit,
        "git_dirty": dirty,
        "date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
        "python": platform.python_version(),
    }
    out.update({name.replace("-", "_"): package_version(name) for name in PACKAGES})
    out.update({"cpu_model": cpu_model(), "cpu_count": os.cpu_count(), "platform": platform.platform()})
    return out
