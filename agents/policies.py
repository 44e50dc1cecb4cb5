"""Resolve a policy spec into an object with ``predict``.

A spec is one of:

* ``"expert"`` — :class:`agents.expert.ExpertPolicy` (BJA* + improved DWA);
* ``"classic"`` — :class:`agents.expert.ClassicPolicy` (A* + classic DWA);
* a path to a stable-baselines3 ``.zip`` — loaded with ``agents.training.load_policy(path, env)``
  (torch and stable-baselines3 are imported only then; loading unpickles code: only load files you
  trust);
* an object with a ``predict(obs, state=None, episode_start=None, deterministic=True)`` method;
* a factory ``env -> policy`` (any callable without ``predict``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

#: names accepted as policy specs
POLICY_NAMES = ("expert", "classic")


def policy_label(spec: Any) -> str:
    """A short name for a spec (for tables and plot legends)."""
    if isinstance(spec, str):
        return Path(spec).stem if spec.endswith(".zip") else spec
    if isinstance(spec, Path):
        return spec.stem
    name = getattr(spec, "__name__", None) or type(spec).__name__
    return str(name)


def resolve_policy(spec: Any, env: Any) -> Any:
    """The policy for ``env`` described by ``spec`` (see the module docstring)."""
    if isinstance(spec, (str, Path)):
        text = str(spec)
        if text == "expert":
            from agents.expert import ExpertPolicy

            return ExpertPolicy(env)
        if text == "classic":
            from agents.expert import ClassicPolicy

            return ClassicPolicy(env)
        if text.endswith(".zip"):
            path = Path(text)
            if not path.is_file():
                raise ValueError(f"policy file {text!r} does not exist")
            try:
                from agents.training import load_policy
            except ImportError as exc:
                raise ValueError(f"loading {text!r} needs the 'rl' extra (stable-baselines3, torch): "
                                 f"{exc}") from exc
            return load_policy(path, env)
        raise ValueError(f"unknown policy {text!r}: use one of {', '.join(POLICY_NAMES)} or a path to "
                         "a stable-baselines3 .zip")
    if hasattr(spec, "predict") and not isinstance(spec, type):
        return spec
    if callable(spec):
        policy = spec(env)
        if not hasattr(policy, "predict"):
            raise ValueError(f"policy factory {policy_label(spec)!r} returned {type(policy).__name__}, "
                             "which has no predict()")
        return policy
    raise ValueError(f"cannot make a policy from {type(spec).__name__}: give 'expert', 'classic', a .zip "
                     "path, an object with predict() or a factory env -> policy")
