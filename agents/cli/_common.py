"""Argument checks shared by the subcommands: each turns a user's mistake into a ``ValueError``
naming the option, before any work is done or any folder is made."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

#: the one line printed when a subcommand needs the ``rl`` extra and it is not installed
RL_EXTRA_HINT = ('needs the rl extra (torch, stable-baselines3); install it with: pip install "bjadwa[rl]" '
                 '(from a checkout: pip install -e ".[rl]"; CPU-only torch first: '
                 'pip install torch --index-url https://download.pytorch.org/whl/cpu)')
#: the modules of the ``rl`` extra
RL_MODULES = frozenset({"torch", "stable_baselines3", "tensorboard", "tqdm", "rich"})


def json_arg(text: str | None, what: str) -> dict[str, Any] | None:
    """A JSON object given inline or as the path of a ``.json`` file (``what``: the option name)."""
    if text is None:
        return None
    path = Path(text)
    if path.suffix == ".json" and not path.is_file():
        raise ValueError(f"--{what}: no such file {text!r}")
    source = path.read_text() if path.suffix == ".json" else text
    try:
        value = json.loads(source)
    except json.JSONDecodeError as exc:
        raise ValueError(f"--{what}: not valid JSON ({exc}): {text!r}") from exc
    if not isinstance(value, dict):
        raise ValueError(f"--{what}: expected a JSON object, got {type(value).__name__}")
    return value


def check_env_id(env_id: str) -> None:
    """A ``ValueError`` listing the bjadwa ids unless ``env_id`` is a registered Gymnasium id."""
    import gymnasium as gym

    import bjadwa_env

    try:
        gym.spec(env_id)
    except gym.error.Error as exc:
        raise ValueError(f"unknown env id {env_id!r}; the bjadwa ids are {', '.join(bjadwa_env.ENV_IDS)}"
                         ) from exc


def check_config(env_id: str, config: dict[str, Any] | None) -> None:
    """Build (and close) the env once, so a bad ``--config`` key is refused before any work."""
    from agents.envs import make_env

    make_env(env_id, config).close()


def check_positive(**values: int | None) -> None:
    """Each ``--name`` given must be >= 1 (``None``: not given)."""
    _check_at_least(1, values)


def check_non_negative(**values: int | None) -> None:
    """Each ``--name`` given must be >= 0 (``None``: not given)."""
    _check_at_least(0, values)


def _check_at_least(low: int, values: dict[str, int | None]) -> None:
    for name, value in values.items():
        if value is not None and value < low:
            raise ValueError(f"--{name.replace('_', '-')} must be >= {low}, got {value}")


def check_output_dir(path: str | Path, option: str, overwrite: bool | None = None) -> Path:
    """``path`` as a folder to write into, not made yet: an existing file is refused, and with
    ``overwrite=False`` so is a non-empty folder (``None``: a non-empty folder is fine)."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{option} {str(out)!r} is a file, not a folder")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ValueError(f"{option} {str(out)!r}: {str(parent)!r} is a file, not a folder")
            break
    if overwrite is False and out.is_dir() and any(out.iterdir()):
        raise ValueError(f"{option} {str(out)!r} already holds files; pass --overwrite to write into it "
                         "anyway, or choose another folder")
    return out
