"""``make_env``: the one way ``agents`` builds an env (evaluation, training, demonstrations, the
Ray workers and the CLI all call it)."""

from __future__ import annotations

import copy
from typing import Any

import gymnasium as gym


def ensure_registered(env_id: str) -> None:
    """Import ``bjadwa_env`` (which registers the ``bjadwa/*`` ids) when ``env_id`` needs it.

    Gymnasium 1.x has no plugin entry points, so a fresh (sub)process must import the package
    before ``gym.make``. Ids of the form ``"module:name"`` are left to Gymnasium.
    """
    if env_id.startswith("bjadwa/") and env_id not in gym.registry:
        import bjadwa_env  # noqa: F401  (registers the ids)


def make_env(env_id: str, config: dict[str, Any] | None = None, frames: int = 1,
             render_mode: str | None = None, **kwargs: Any) -> gym.Env:
    """``gym.make(env_id, config=config, render_mode=render_mode, **kwargs)`` with the bjadwa ids
    registered first, wrapped in :class:`bjadwa_env.wrappers.FrameStack` when ``frames > 1``.

    An id that is not registered is a ``ValueError`` naming it. ``config`` (deep-copied) and
    ``render_mode`` are passed only when given, so built-in Gymnasium envs (which take no
    ``config``) work too. Module-level, hence picklable for ``SubprocVecEnv`` workers.
    """
    from bjadwa_env.wrappers import stack_frames

    if not isinstance(env_id, str):
        raise ValueError(f"env id must be a string, got {type(env_id).__name__}")
    ensure_registered(env_id)
    try:
        gym.spec(env_id)
    except gym.error.Error as exc:
        import bjadwa_env

        raise ValueError(f"unknown env id {env_id!r}; the bjadwa ids are {', '.join(bjadwa_env.ENV_IDS)}"
                         ) from exc
    if config:
        kwargs["config"] = copy.deepcopy(config)
    if render_mode is not None:
        kwargs["render_mode"] = render_mode
    return stack_frames(gym.make(env_id, **kwargs), frames)
