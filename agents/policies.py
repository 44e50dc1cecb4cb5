"""Resolve a policy spec into an object with ``predict``.

A spec is one of:

* ``"expert"`` — :class:`agents.expert.ExpertPolicy` (BJA* + improved DWA);
* ``"classic"`` — :class:`agents.expert.ClassicPolicy` (A* + classic DWA);
* a path to a stable-baselines3 ``.zip`` — loaded with ``agents.training.load_policy(path, env)``
  (torch and stable-baselines3 are imported only then; loading unpickles code: only load files you
  trust);
* a folder of an RLlib run (``bjadwa train --engine rllib``) or one of its checkpoints — loaded with
  ``agents.rllib.load_rllib_policy(path, env)`` (the ``distributed`` extra; reads JSON and plain
  arrays only);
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
        if Path(text).is_dir():
            from agents.rllib import is_rllib_run, load_rllib_policy

            if not is_rllib_run(text):
                raise ValueError(f"policy folder {text!r} is not an RLlib run or checkpoint folder "
                                 "(no bjadwa_rllib.json)")
            return load_rllib_policy(text, env)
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
        raise ValueError(f"unknown policy {text!r}: use one of {', '.join(POLICY_NAMES)}, a path to "
                         "a stable-baselines3 .zip or an RLlib run folder")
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


class FrameStackPolicy:
    """A model trained on stacked frames (:mod:`bjadwa_env.wrappers`) driving an env that gives
    single observations: it keeps the :class:`bjadwa_env.wrappers.ObservationHistory` itself.

    ``predict`` follows stable-baselines3's signature for one env (unbatched observations): an
    ``episode_start`` that is true (or the first call) starts a new history at ``obs``. The
    wrapped model is ``.model``.
    """

    def __init__(self, model: Any, observation_space: Any) -> None:
        from bjadwa_env.wrappers import ObservationHistory

        self.model = model
        self.frames = int(getattr(model, "bjadwa_frames", 1))
        self.history = ObservationHistory(observation_space, self.frames)
        self.observation_space = observation_space
        self.action_space = model.action_space
        self._started = False

    def reset(self) -> None:
        """Forget the episode (the next ``predict`` starts a new history)."""
        self._started = False

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[Any, Any]:
        import numpy as np

        start = not self._started or (episode_start is not None and bool(np.any(episode_start)))
        stacked = self.history.reset(observation) if start else self.history.push(observation)
        self._started = True
        return self.model.predict(stacked, state=state, deterministic=deterministic)[0], state


def command_grid(model_space: Any, env: Any):
    """The :class:`bjadwa_env.action.MultiDiscreteAction` through which a model with action space
    ``model_space`` (``MultiDiscrete([speeds, steers])``) drives ``env``'s continuous ``Box(2)``
    action (the grid spans the env's vehicle limits); None when ``model_space`` is no such grid or
    the env is not a continuous bjadwa env."""
    from gymnasium import spaces

    from bjadwa_env.action import ContinuousAction, MultiDiscreteAction

    base = getattr(env, "unwrapped", env)
    if not (isinstance(model_space, spaces.MultiDiscrete) and model_space.shape == (2,)
            and isinstance(getattr(base, "action_type", None), ContinuousAction)):
        return None
    speeds, steers = (int(n) for n in model_space.nvec)
    return MultiDiscreteAction(base.config.vehicle, speeds, steers)


class GridCommandPolicy:
    """A model with a ``MultiDiscrete([speeds, steers])`` action space (a categorical behaviour
    clone, :func:`agents.bc.behaviour_clone` with ``action_grid``) driving a continuous
    bjadwa env: ``predict`` returns the env's ``Box`` action of the model's grid command.

    ``predict`` follows stable-baselines3's signature for one env (unbatched observations);
    ``.model`` is the wrapped model (or policy, e.g. a :class:`FrameStackPolicy`).
    """

    def __init__(self, model: Any, env: Any) -> None:
        self.grid = command_grid(model.action_space, env)
        if self.grid is None:
            raise ValueError(f"GridCommandPolicy needs a model with a MultiDiscrete([speeds, steers]) action "
                             f"space and a continuous bjadwa env, got {model.action_space} and "
                             f"{getattr(env, 'action_space', None)}")
        self.model = model
        self.observation_space = getattr(model, "observation_space", env.observation_space)
        self.action_space = env.action_space

    def reset(self) -> None:
        """Forget the episode (passed on to a wrapped policy that keeps a history)."""
        if hasattr(self.model, "reset"):
            self.model.reset()

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[Any, Any]:
        import numpy as np

        action, state = self.model.predict(observation, state=state, episode_start=episode_start,
                                           deterministic=deterministic)
        return self.grid.continuous_action(np.asarray(action, dtype=np.int64).reshape(2)), state


def env_policy(model: Any, env: Any) -> Any:
    """``model`` as a policy for ``env``: wrapped in :class:`GridCommandPolicy` when it acts on a
    command grid and ``env`` is continuous, else ``model`` itself."""
    if command_grid(getattr(model, "action_space", None), env) is not None:
        return GridCommandPolicy(model, env)
    return model


def grid_command_env(env: Any, speeds: int, steers: int) -> Any:
    """``env`` (a continuous bjadwa env) behind a ``gym.ActionWrapper`` whose action space is
    ``MultiDiscrete([speeds, steers])``, each grid action executed as its continuous command:
    the spaces a categorical clone is built on."""
    import gymnasium as gym

    from bjadwa_env.action import ContinuousAction, MultiDiscreteAction

    base = env.unwrapped
    if not isinstance(getattr(base, "action_type", None), ContinuousAction):
        raise ValueError(f"a command grid needs a bjadwa env with the continuous action type, got "
                         f"{env.action_space}")
    wrapper = gym.ActionWrapper(env)
    grid = MultiDiscreteAction(base.config.vehicle, speeds, steers)
    wrapper.action_space = grid.space
    wrapper.action = grid.continuous_action
    return wrapper
