"""Expert demonstrations: the :class:`Demonstrations` data set (one row per step, episodes
delimited; saveable to ``.npz`` of plain arrays, no pickles) and :func:`collect_demonstrations`,
which records seeded episodes of :class:`agents.expert.ExpertPolicy` (or any object with an
SB3-style ``predict``), optionally with DART noise or a DAgger driver.

Behaviour cloning on them is :mod:`agents.bc`; DAgger, which alternates recording and cloning,
is :mod:`agents.aggregation`.
"""

from __future__ import annotations

import contextlib
import importlib
import json
import os
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents.envs import make_env
from agents.progress import Progress, compile_progress

#: observations: one array ``[N, ...]``, or for a ``Dict`` observation space a dict of them
Observations = np.ndarray | dict[str, np.ndarray]


def obs_len(obs: Observations) -> int:
    """Number of rows of a (possibly dict) observation batch."""
    return len(next(iter(obs.values()))) if isinstance(obs, dict) else len(obs)


def obs_take(obs: Observations, rows) -> Observations:
    """Rows ``rows`` of a (possibly dict) observation batch."""
    return {k: v[rows] for k, v in obs.items()} if isinstance(obs, dict) else obs[rows]


def obs_concat(parts: list[Observations]) -> Observations:
    """Concatenate (possibly dict) observation batches."""
    if isinstance(parts[0], dict):
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return np.concatenate(parts)


def obs_stack(rows: list) -> Observations:
    """Stack single observations (arrays or dicts of arrays) into a float32 batch."""
    if isinstance(rows[0], dict):
        return {k: np.stack([np.asarray(r[k], dtype=np.float32) for r in rows]) for k in rows[0]}
    return np.stack([np.asarray(r, dtype=np.float32) for r in rows])


def obs_shapes(obs: Observations) -> dict[str, tuple] | tuple:
    """Per-row shape(s) of an observation batch."""
    return {k: v.shape[1:] for k, v in obs.items()} if isinstance(obs, dict) else obs.shape[1:]


def space_shapes(space) -> dict[str, tuple] | tuple:
    """Per-row shape(s) an observation space produces (a Dict space gives a dict)."""
    from gymnasium import spaces

    if isinstance(space, spaces.Dict):
        return {k: sub.shape for k, sub in space.spaces.items()}
    return space.shape


@dataclass
class Demonstrations:
    """Expert trajectories: one row per step, episodes delimited by ``episode_starts``.

    Attributes:
        observations: ``[N, *obs_shape]`` float32, the observation each action answered (for a
            ``Dict`` observation space, a dict of such arrays).
        actions: ``[N, *act_shape]`` float32, the expert's actions (in the env's action space).
        rewards: ``[N]`` float32, the rewards those actions earned.
        episode_starts: ``[E]`` int64, index of each episode's first step (ascending, first 0).
        returns: ``[E]`` float64 undiscounted episode returns.
        successes: ``[E]`` bool, ``info["is_success"]`` at the episode's end.
        seeds: ``[E]`` int64, the ``reset(seed=...)`` of each episode.
        env_id, config: what the demonstrations were recorded on.
        frames: observations stacked over this many steps (:mod:`bjadwa_env.wrappers`; 1 = none).
        collisions: ``[E]`` bool, the episode ended in a collision (None: not recorded).
        weights: ``[N]`` float sample weights for cloning (None: all 1; see
            :func:`agents.aggregation.failure_weights`).
    """

    observations: Observations
    actions: np.ndarray
    rewards: np.ndarray
    episode_starts: np.ndarray
    returns: np.ndarray
    successes: np.ndarray
    seeds: np.ndarray
    env_id: str
    config: dict[str, Any] | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    frames: int = 1
    collisions: np.ndarray | None = None
    weights: np.ndarray | None = None

    def __post_init__(self) -> None:
        n, e = obs_len(self.observations), len(self.episode_starts)
        if len(self.actions) != n or len(self.rewards) != n:
            raise ValueError(f"Demonstrations: {n} observations but {len(self.actions)} actions and "
                             f"{len(self.rewards)} rewards")
        if self.collisions is not None:
            self.collisions = np.asarray(self.collisions, dtype=bool)
        if self.weights is not None:
            self.weights = np.asarray(self.weights, dtype=np.float64)
            if len(self.weights) != n or not np.all(np.isfinite(self.weights) & (self.weights >= 0)):
                raise ValueError(f"Demonstrations.weights must be {n} finite values >= 0")
        per_episode = ["returns", "successes", "seeds"] + ([] if self.collisions is None else ["collisions"])
        for name in per_episode:
            if len(getattr(self, name)) != e:
                raise ValueError(f"Demonstrations: {e} episodes but {len(getattr(self, name))} {name}")
        starts = np.asarray(self.episode_starts)
        if e and (starts[0] != 0 or np.any(np.diff(starts) <= 0) or starts[-1] >= n):
            raise ValueError("Demonstrations.episode_starts must ascend strictly from 0 within the steps")

    @property
    def n_episodes(self) -> int:
        return len(self.episode_starts)

    @property
    def lengths(self) -> np.ndarray:
        """Steps per episode."""
        return np.diff(np.append(self.episode_starts, self.n_steps))

    @property
    def n_steps(self) -> int:
        return obs_len(self.observations)

    @property
    def success_rate(self) -> float:
        return float(np.mean(self.successes)) if self.n_episodes else float("nan")

    def keyframe_weights(self, strength: float) -> np.ndarray:
        """``[N]`` sample weights ``1 + strength · Σ_j |a_t,j − a_{t−1},j|`` (0 change at an
        episode's first step), scaled to mean 1: larger where the expert changed its action."""
        change = np.zeros(self.n_steps)
        if self.n_steps > 1:
            change[1:] = np.abs(np.diff(self.actions.reshape(self.n_steps, -1), axis=0)).sum(axis=1)
        change[self.episode_starts] = 0.0
        w = 1.0 + float(strength) * change
        return w / w.mean()

    def episode_index(self) -> np.ndarray:
        """``[N]`` the episode each step belongs to."""
        return np.repeat(np.arange(self.n_episodes), self.lengths)

    def returns_to_go(self, gamma: float) -> np.ndarray:
        """``[N]`` discounted return from each step to its episode's end (the value target)."""
        from scipy.signal import lfilter

        out = np.empty(len(self.rewards), dtype=np.float64)
        for s, ln in zip(self.episode_starts, self.lengths, strict=True):
            # G_t = r_t + γ G_{t+1}: a first-order IIR filter run backwards over the episode
            episode = self.rewards[s:s + ln][::-1].astype(np.float64)
            out[s:s + ln] = lfilter([1.0], [1.0, -gamma], episode)[::-1]
        return out

    def subset(self, episodes: np.ndarray) -> Demonstrations:
        """The demonstrations of the given episode indices (in that order)."""
        episodes = np.asarray(episodes, dtype=np.int64)
        starts, lengths = self.episode_starts[episodes], self.lengths[episodes]
        rows = np.concatenate([np.arange(s, s + ln) for s, ln in zip(starts, lengths, strict=True)]) \
            if len(episodes) else np.zeros(0, dtype=np.int64)
        return Demonstrations(
            observations=obs_take(self.observations, rows), actions=self.actions[rows],
            rewards=self.rewards[rows],
            episode_starts=np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
            if len(episodes) else np.zeros(0, dtype=np.int64),
            returns=self.returns[episodes], successes=self.successes[episodes], seeds=self.seeds[episodes],
            env_id=self.env_id, config=self.config, meta=dict(self.meta), frames=self.frames,
            collisions=None if self.collisions is None else self.collisions[episodes],
            weights=None if self.weights is None else self.weights[rows],
        )

    @classmethod
    def concatenate(cls, parts: list[Demonstrations]) -> Demonstrations:
        """One set from several (same env and spaces), e.g. DAgger's aggregated rounds."""
        if not parts:
            raise ValueError("concatenate needs at least one Demonstrations")
        if len({p.frames for p in parts}) > 1:
            frames = sorted({p.frames for p in parts})
            raise ValueError(f"cannot concatenate demonstrations recorded with {frames} stacked frames")
        offsets = np.cumsum([0] + [p.n_steps for p in parts[:-1]])
        return cls(
            observations=obs_concat([p.observations for p in parts]),
            actions=np.concatenate([p.actions for p in parts]),
            rewards=np.concatenate([p.rewards for p in parts]),
            episode_starts=np.concatenate([p.episode_starts + o
                                           for p, o in zip(parts, offsets, strict=True)]),
            returns=np.concatenate([p.returns for p in parts]),
            successes=np.concatenate([p.successes for p in parts]),
            seeds=np.concatenate([p.seeds for p in parts]),
            env_id=parts[0].env_id, config=parts[0].config,
            meta={"parts": [p.meta for p in parts]}, frames=parts[0].frames,
            collisions=None if any(p.collisions is None for p in parts)
            else np.concatenate([p.collisions for p in parts]),
            weights=None if all(p.weights is None for p in parts)
            else np.concatenate([np.ones(p.n_steps) if p.weights is None else p.weights for p in parts]),
        )

    def split(self, held_out: float, seed: int = 0) -> tuple[Demonstrations, Demonstrations]:
        """(train, validation) split by whole episodes; ``held_out`` is the validation fraction
        (rounded up, but always leaving one training episode)."""
        if not 0.0 <= held_out < 1.0:
            raise ValueError(f"held_out must be in [0, 1), got {held_out}")
        order = np.random.default_rng(seed).permutation(self.n_episodes)
        # at least one episode stays for training (a single episode gives an empty validation set)
        n_val = min(int(np.ceil(held_out * self.n_episodes)), self.n_episodes - 1) if held_out > 0 else 0
        return self.subset(np.sort(order[n_val:])), self.subset(np.sort(order[:n_val]))

    def save(self, path: str | os.PathLike) -> Path:
        """Write a compressed ``.npz`` of plain arrays (loads without unpickling)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        header = json.dumps({"env_id": self.env_id, "config": self.config, "meta": self.meta,
                             "frames": self.frames}, default=str)
        obs = ({f"observations.{k}": v for k, v in self.observations.items()}
               if isinstance(self.observations, dict) else {"observations": self.observations})
        optional = {name: getattr(self, name) for name in ("collisions", "weights")
                    if getattr(self, name) is not None}
        np.savez_compressed(path, **obs, **optional, actions=self.actions, rewards=self.rewards,
                            episode_starts=self.episode_starts, returns=self.returns,
                            successes=self.successes, seeds=self.seeds, header=np.array(header))
        return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")

    @classmethod
    def load(cls, path: str | os.PathLike) -> Demonstrations:
        """Read a file written by :meth:`save`: plain arrays (``allow_pickle=False``) and a JSON
        header. Nothing in it can import or run code: its ``env_id`` must be a registered
        Gymnasium id (the bjadwa ids, or one registered before loading) without a ``module:``
        part, else a ``ValueError`` names it; every malformed part is a ``ValueError`` naming the
        file."""
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"demonstrations file not found: {path}")
        try:
            data = np.load(path, allow_pickle=False)
        except (OSError, ValueError, zipfile.BadZipFile) as exc:
            raise ValueError(f"{path}: not a demonstrations file (.npz of plain arrays): {exc}") from exc
        if not hasattr(data, "files"):
            raise ValueError(f"{path}: not a demonstrations file (one array, not an .npz archive)")
        try:
            with data:
                return cls._from_npz(path, data)
        except (OSError, zipfile.BadZipFile, KeyError) as exc:
            raise ValueError(f"{path}: damaged demonstrations file: {exc}") from exc
        except ValueError as exc:
            msg = str(exc)
            raise ValueError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from exc

    @classmethod
    def _from_npz(cls, path: Path, data) -> Demonstrations:
        dict_keys = [f.split(".", 1)[1] for f in data.files if f.startswith("observations.")]
        missing = {"actions", "rewards", "episode_starts", "returns", "successes",
                   "seeds", "header"} - set(data.files)
        if not dict_keys and "observations" not in data.files:
            missing.add("observations")
        if missing:
            raise ValueError(f"{path}: not a demonstrations file (missing {', '.join(sorted(missing))})")
        try:
            header = json.loads(str(data["header"]))
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: the header is not valid JSON ({exc})") from exc
        if not isinstance(header, dict) or "env_id" not in header:
            raise ValueError(f"{path}: the header must be a JSON object with an 'env_id'")
        env_id = checked_env_id(header["env_id"], f"{path}: env_id")
        config = header.get("config")
        if config is not None and not isinstance(config, dict):
            raise ValueError(f"{path}: the header's config must be a JSON object or null, got {config!r}")
        meta = header.get("meta", {})
        frames = header.get("frames", 1)
        if not isinstance(meta, dict):
            raise ValueError(f"{path}: the header's meta must be a JSON object, got {meta!r}")
        if isinstance(frames, bool) or not isinstance(frames, int) or frames < 1:
            raise ValueError(f"{path}: the header's frames must be an integer >= 1, got {frames!r}")
        obs = ({k: data[f"observations.{k}"] for k in dict_keys} if dict_keys else data["observations"])
        return cls(observations=obs, actions=data["actions"], rewards=data["rewards"],
                   episode_starts=data["episode_starts"], returns=data["returns"],
                   successes=data["successes"], seeds=data["seeds"], env_id=env_id,
                   config=config, meta=meta, frames=frames,
                   collisions=data["collisions"] if "collisions" in data.files else None,
                   weights=data["weights"] if "weights" in data.files else None)

    def check_provenance(self, env_id: str, config: dict[str, Any] | None, frames: int | None = None) -> None:
        """A ``ValueError`` naming both sides unless these demonstrations were recorded on
        ``env_id`` with the same resolved config (defaults filled in, so ``None`` and ``{}`` and
        the defaults spelled out agree) and, when given, ``frames`` stacked frames."""
        if self.env_id != env_id:
            raise ValueError(f"the demonstrations were recorded on {self.env_id!r}, not on {env_id!r}; "
                             "record them on this env (drop --demos-file) or train on theirs")
        ours, theirs = _resolved_config(env_id, config), _resolved_config(env_id, self.config)
        if ours != theirs:
            diff = _config_diff(theirs, ours)
            raise ValueError(f"the demonstrations were recorded on {env_id!r} with config {self.config!r}, "
                             f"but this run uses config {config!r} (differing keys: {diff})")
        if frames is not None and int(frames) != self.frames:
            raise ValueError(f"the demonstrations hold {self.frames} stacked frames, but this run uses "
                             f"{frames}")


def checked_env_id(env_id: Any, what: str) -> str:
    """``env_id`` read from a file, if it is a registered Gymnasium id with no ``module:`` part
    (``gym.make`` would import that module); else a ``ValueError`` naming it."""
    import gymnasium as gym

    import bjadwa_env

    if not isinstance(env_id, str) or ":" in env_id or env_id not in gym.registry:
        raise ValueError(f"{what} {env_id!r} is not a registered env id (ids read from files may not "
                         f"name a module to import); the bjadwa ids are {', '.join(bjadwa_env.ENV_IDS)}")
    return env_id


def _resolved_config(env_id: str, config: dict[str, Any] | None):
    """The full config dataclass of a bjadwa ``env_id`` (the dict itself for other envs)."""
    import gymnasium as gym

    entry = gym.spec(env_id).entry_point
    if isinstance(entry, str) and entry.startswith("bjadwa_env."):
        from bjadwa_env.config import from_dict

        module, _, name = entry.partition(":")
        cls = getattr(importlib.import_module(module), name).config_class
        return from_dict(cls, config)
    return config or {}


def _config_diff(a: Any, b: Any) -> list[str]:
    import dataclasses

    if dataclasses.is_dataclass(a) and dataclasses.is_dataclass(b):
        flat_a = dict(_flat(dataclasses.asdict(a)))
        flat_b = dict(_flat(dataclasses.asdict(b)))
    else:
        flat_a, flat_b = dict(_flat(a or {})), dict(_flat(b or {}))
    return sorted(k for k in set(flat_a) | set(flat_b) if flat_a.get(k) != flat_b.get(k))


def _flat(d: dict[str, Any], prefix: str = ""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flat(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v



def _resolve_policy(policy, env):
    """``policy`` itself if it has ``predict``; ``policy(env)`` if callable; the expert if None."""
    if policy is None:
        from agents.expert import ExpertPolicy

        return ExpertPolicy(env)
    if hasattr(policy, "predict"):
        return policy
    if callable(policy):
        return policy(env)
    raise ValueError(f"policy must have predict(...) or be a factory policy(env), "
                     f"got {type(policy).__name__}")


def collect_demonstrations(env_id: str, n_episodes: int, seed: int = 0, config: dict[str, Any] | None = None,
                           policy=None, deterministic: bool = True, action_noise: float = 0.0,
                           driver=None, driver_fraction: float = 1.0, frames: int = 1,
                           progress: bool = True, workers: int | None = None) -> Demonstrations:
    """Record ``n_episodes`` episodes of ``policy`` (default: ``ExpertPolicy``) on ``env_id``.

    Episode ``i`` starts from ``env.reset(seed=seed + i)``, so the same arguments give the same
    demonstrations bit for bit. ``policy`` is an object with an SB3-style
    ``predict(obs, state, episode_start, deterministic) -> (action, state)`` or a factory called
    with the env (``ExpertPolicy`` needs the env: it reads the map and movers through
    ``env.unwrapped``, which is privileged information the learner does not get).

    The recorded label is always ``policy``'s action. Two options widen the states it is asked
    about beyond its own trajectories (against the compounding errors of plain cloning):

    * ``action_noise`` (DART, Laskey et al. 2017): the env executes the label plus Gaussian noise
      of this standard deviation (in action units, then clipped to the action space).
    * ``driver`` (DAgger, Ross et al. 2011): an SB3 model/policy whose deterministic action is
      executed instead of the label on a ``driver_fraction`` of the steps (drawn per step).
    The noise and the mixing of episode ``i`` draw from ``np.random.default_rng([seed + i, 1])``, so
    they are reproducible and every episode depends on its own seed only.
    ``successes`` and ``returns`` then describe the executed (perturbed) episodes.

    ``frames > 1`` records the observations of the last ``frames`` steps stacked
    (:class:`bjadwa_env.wrappers.FrameStack`), for a policy with that memory. ``progress``: report
    the episodes recorded (and a first run's numba compilation) on stderr.

    ``workers=K``: the episodes run as Ray tasks, at most K at once (:mod:`agents.distributed`;
    ``policy`` then a spec each worker rebuilds: None, a factory, or a learnt model), giving the
    serial run's demonstrations.
    """
    if not isinstance(n_episodes, int | np.integer) or n_episodes < 1:
        raise ValueError(f"n_episodes must be a positive integer, got {n_episodes!r}")
    if not (np.isfinite(action_noise) and action_noise >= 0):
        raise ValueError(f"action_noise must be >= 0, got {action_noise!r}")
    if not 0.0 <= driver_fraction <= 1.0:
        raise ValueError(f"driver_fraction must be in [0, 1], got {driver_fraction!r}")
    if workers is not None:
        from agents.distributed import check_workers, collect_parts

        kwargs = {"config": config, "policy": policy, "deterministic": deterministic,
                  "action_noise": action_noise, "driver": driver, "driver_fraction": driver_fraction,
                  "frames": frames}
        parts = collect_parts(env_id, int(n_episodes), int(seed), check_workers(workers), kwargs)
        demos = Demonstrations.concatenate(parts)
        demos.meta = parts[0].meta | {"wall_s": sum(p.meta["wall_s"] for p in parts), "workers": workers}
        return demos
    env = make_env(env_id, config, frames)
    stack = contextlib.ExitStack()
    if driver is not None:
        from agents.policies import env_policy

        driver = env_policy(driver, env)  # a categorical clone drives through its command grid
    low, high = env.action_space.low, env.action_space.high
    bar = Progress(int(n_episodes), f"record demonstrations on {env_id}", enabled=progress)
    try:
        stack.enter_context(compile_progress(progress))
        stack.enter_context(bar)
        actor = _resolve_policy(policy, env)
        obs_rows, act_rows, rew_rows, starts, returns, successes, collisions = [], [], [], [], [], [], []
        t0 = time.perf_counter()
        for i in range(int(n_episodes)):
            obs, _ = env.reset(seed=int(seed) + i)
            rng = np.random.default_rng([int(seed) + i, 1])  # per episode: chunks reproduce the serial run
            starts.append(len(obs_rows))
            state, episode_start, total, info, done = None, True, 0.0, {}, False
            while not done:
                label, state = actor.predict(obs, state=state, episode_start=np.array([episode_start]),
                                             deterministic=deterministic)
                label = np.asarray(label, dtype=np.float32).reshape(env.action_space.shape)
                executed = label
                if driver is not None and rng.random() < driver_fraction:
                    executed = np.asarray(driver.predict(obs, deterministic=True)[0], np.float32)
                if action_noise > 0:
                    noise = rng.normal(0.0, action_noise, size=label.shape)
                    executed = np.clip(executed + noise, low, high).astype(np.float32)
                next_obs, reward, terminated, truncated, info = env.step(executed)
                obs_rows.append(obs)
                act_rows.append(label)
                rew_rows.append(float(reward))
                total += float(reward)
                obs, episode_start, done = next_obs, False, terminated or truncated
            returns.append(total)
            successes.append(bool(info.get("is_success", False)))
            collisions.append(str(info.get("collision", "none")) != "none")
            bar.update(1, f"{sum(successes)} reached the goal")
        wall = time.perf_counter() - t0
    finally:
        stack.close()
        env.close()
    return Demonstrations(
        observations=obs_stack(obs_rows), actions=np.stack(act_rows),
        rewards=np.asarray(rew_rows, np.float32),
        episode_starts=np.asarray(starts, np.int64), returns=np.asarray(returns, np.float64),
        successes=np.asarray(successes, bool), seeds=np.arange(int(seed), int(seed) + int(n_episodes)),
        env_id=env_id, config=config, frames=int(frames), collisions=np.asarray(collisions, bool),
        meta={"policy": type(actor).__name__, "deterministic": deterministic, "wall_s": wall,
              "action_noise": float(action_noise),
              "driver": None if driver is None else type(driver).__name__,
              "driver_fraction": float(driver_fraction) if driver is not None else 0.0},
    )

