"""Observation history for memory-less policies: the last ``frames`` observations side by side.

The planner expert decides from state the observation does not show (its stop line, held for
whole replanning intervals; whether it has committed to a gap), so a policy that sees one frame
cannot tell "waiting" from "about to go". Stacking a few frames lets it see its own recent speed
and the movers' recent motion.

:class:`FrameStack` wraps an env (for training and demonstrations); :class:`ObservationHistory`
is the stacking itself, shared with :class:`agents.policies`' policy-side stacking so that a
stacked model also drives an unwrapped env (``bjadwa evaluate``, ``agents.evaluation.compare``)
with exactly the observations it was trained on.

Layout: a ``Box`` of shape ``(n,)`` becomes ``(frames · n,)`` — newest frame first, then the one
before, …; a ``Dict`` stacks each key the same way (1-D, so SB3's ``MultiInputPolicy`` flattens
it without a warning). After ``reset`` the missing older frames repeat the first observation
(Gymnasium's ``FrameStackObservation(padding_type="reset")`` convention).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces


def _check_frames(frames: int) -> int:
    if isinstance(frames, bool) or not isinstance(frames, int | np.integer) or frames < 1:
        raise ValueError(f"frames must be a positive integer, got {frames!r}")
    return int(frames)


def stacked_space(space: spaces.Space, frames: int) -> spaces.Space:
    """The observation space of ``frames`` stacked observations of ``space`` (see the module
    docstring); ``ValueError`` for spaces other than 1-D ``Box`` or a ``Dict`` of them."""
    frames = _check_frames(frames)
    if isinstance(space, spaces.Dict):
        return spaces.Dict({k: stacked_space(sub, frames) for k, sub in space.spaces.items()})
    if not isinstance(space, spaces.Box) or len(space.shape) != 1:
        raise ValueError(f"frame stacking needs a 1-D Box or a Dict of them, got {space}")
    return spaces.Box(np.tile(space.low, frames), np.tile(space.high, frames), dtype=space.dtype)


class ObservationHistory:
    """The last ``frames`` observations of ``space``, stacked newest first.

    ``reset(obs)`` starts an episode (older frames repeat ``obs``); ``push(obs)`` appends the next
    observation; both return the stacked observation.
    """

    def __init__(self, space: spaces.Space, frames: int) -> None:
        self.frames = _check_frames(frames)
        self.space = stacked_space(space, self.frames)
        self._buffers: dict[str, np.ndarray] | np.ndarray | None = None

    def _stack(self, buf: np.ndarray, obs: Any, reset: bool) -> np.ndarray:
        obs = np.asarray(obs, dtype=buf.dtype).reshape(-1)
        if reset:
            buf[:] = obs
        else:
            buf[1:] = buf[:-1].copy()
            buf[0] = obs
        return buf.reshape(-1).copy()

    def _observe(self, obs: Any, reset: bool) -> Any:
        if isinstance(self.space, spaces.Dict):
            if self._buffers is None or reset:
                self._buffers = {k: np.empty((self.frames, sub.shape[0] // self.frames), dtype=sub.dtype)
                                 for k, sub in self.space.spaces.items()}
            return {k: self._stack(self._buffers[k], obs[k], reset) for k in self.space.spaces}
        if self._buffers is None or reset:
            width = self.space.shape[0] // self.frames
            self._buffers = np.empty((self.frames, width), dtype=self.space.dtype)
        return self._stack(self._buffers, obs, reset)

    def reset(self, obs: Any) -> Any:
        """Start an episode at ``obs``; the stacked observation."""
        return self._observe(obs, True)

    def push(self, obs: Any) -> Any:
        """The stacked observation after ``obs`` (``reset`` must have started the episode)."""
        if self._buffers is None:
            raise ValueError("ObservationHistory.push before reset: start each episode with reset(obs)")
        return self._observe(obs, False)


class FrameStack(gym.Wrapper):
    """Observations of the last ``frames`` steps side by side (see the module docstring).

    ``FrameStack(gym.make("bjadwa/Crossing-v0"), frames=4)`` has a ``Box`` of 4 × 48 values;
    ``frames=1`` returns the env's own observations unchanged.
    """

    def __init__(self, env: gym.Env, frames: int) -> None:
        super().__init__(env)
        self.history = ObservationHistory(env.observation_space, frames)
        self.frames = self.history.frames
        self.observation_space = self.history.space

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        return self.history.reset(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self.history.push(obs), reward, terminated, truncated, info


def stack_frames(env: gym.Env, frames: int) -> gym.Env:
    """``FrameStack(env, frames)``, or ``env`` itself for ``frames == 1``."""
    return env if _check_frames(frames) == 1 else FrameStack(env, frames)
