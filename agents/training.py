"""Reinforcement learning against the bjadwa envs with stable-baselines3 (PPO and SAC).

:func:`train` builds SB3's own vectorised envs (``SubprocVecEnv``, or ``DummyVecEnv`` for one
env — SB3 refuses a Gymnasium ``VectorEnv``), logs to CSV, TensorBoard and stdout, evaluates
every ``eval_freq`` steps on a separate seeded env (``eval/success_rate`` from
``info["is_success"]``), saves checkpoints, the best model and the final model, and can start from
a behaviour-cloned model (``init=``, see :mod:`agents.bc` and :mod:`agents.aggregation`).

**Security.** A stable-baselines3 ``.zip`` holds pickled Python objects: :func:`load_policy`
unpickles it, which runs code from the file. Only load model files you trust. Nothing here loads
a file the caller did not name: :func:`train` writes models but never reads one back unless it
is passed as ``init``.

Typical use::

    from agents import train, load_policy
    model = train("ppo", "bjadwa/Oncoming-v0", total_timesteps=200_000, n_envs=2, seed=0,
                  log_dir="runs/ppo")
    policy = load_policy("runs/ppo/final_model.zip", env)
"""

from __future__ import annotations

import copy
import functools
import json
import os
import warnings
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents.envs import make_env
from agents.provenance import provenance

#: algorithm name -> stable-baselines3 class name
ALGORITHMS: dict[str, str] = {"ppo": "PPO", "sac": "SAC"}

#: hyperparameters used unless ``hyperparams=`` overrides them (SB3 defaults otherwise).
#: The replay buffer is bounded so a SAC run fits comfortably in memory beside five other jobs.
DEFAULT_HYPERPARAMS: dict[str, dict[str, Any]] = {
    "ppo": {
        "n_steps": 1024,
        "batch_size": 256,
        "n_epochs": 10,
        "learning_rate": 3e-4,
        "gamma": 0.99,
        "gae_lambda": 0.95,
        "clip_range": 0.2,
        "ent_coef": 0.0,
        "policy_kwargs": {"net_arch": {"pi": [128, 128], "vf": [128, 128]}},
    },
    "sac": {
        "buffer_size": 200_000,
        "learning_starts": 1_000,
        "batch_size": 256,
        "learning_rate": 3e-4,
        "gamma": 0.99,
        "policy_kwargs": {"net_arch": [128, 128]},
    },
}


def algorithm_class(algo: str) -> type:
    """The stable-baselines3 class for ``algo`` ("ppo" or "sac"); anything else is a ValueError."""
    if not isinstance(algo, str) or algo.lower() not in ALGORITHMS:
        raise ValueError(f"unknown algo {algo!r}: choose one of {', '.join(sorted(ALGORITHMS))}")
    import stable_baselines3

    return getattr(stable_baselines3, ALGORITHMS[algo.lower()])


def model_frames(model) -> int:
    """How many stacked observation frames ``model`` was trained on (1 unless set by
    :func:`agents.bc.behaviour_clone` or :func:`train` with ``frames > 1``)."""
    return int(getattr(model, "bjadwa_frames", 1))


def make_vec_env(env_id: str, n_envs: int, seed: int, config: dict[str, Any] | None = None,
                 monitor_dir: str | None = None, vec_env: str = "subproc", frames: int = 1):
    """SB3 vectorised env: ``SubprocVecEnv`` for ``n_envs > 1``, ``DummyVecEnv`` for one.

    ``vec_env="dummy"`` steps several envs in this process instead: faster when one env step
    is much cheaper than the inter-process round trip (``benchmarks/rl.py --stage throughput``
    measures both; the docs' RL results page shows them).

    Env ``i`` is seeded with ``seed + i`` (SB3's ``make_vec_env`` convention) and wrapped in
    ``Monitor`` so episode returns, lengths and ``is_success`` reach the logger.
    """
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if not isinstance(n_envs, int | np.integer) or n_envs < 1:
        raise ValueError(f"n_envs must be a positive integer, got {n_envs!r}")
    if vec_env not in ("subproc", "dummy"):
        raise ValueError(f"unknown vec_env {vec_env!r}: choose 'subproc' or 'dummy'")
    factory = functools.partial(make_env, env_id, config, frames)
    return sb3_make_vec_env(
        factory, n_envs=int(n_envs), seed=int(seed), monitor_dir=monitor_dir,
        vec_env_cls=SubprocVecEnv if n_envs > 1 and vec_env == "subproc" else DummyVecEnv,
    )


def resolve_hyperparams(algo: str, hyperparams: dict[str, Any] | None = None) -> dict[str, Any]:
    """:data:`DEFAULT_HYPERPARAMS` for ``algo`` updated with ``hyperparams`` (a deep copy)."""
    algorithm_class(algo)
    params = copy.deepcopy(DEFAULT_HYPERPARAMS[algo.lower()])
    for key, value in (hyperparams or {}).items():
        params[key] = copy.deepcopy(value)
    return params


def policy_name(observation_space) -> str:
    """SB3's policy for the space: ``MultiInputPolicy`` for a ``Dict`` space, else ``MlpPolicy``."""
    return "MultiInputPolicy" if isinstance(observation_space, gym.spaces.Dict) else "MlpPolicy"


def build_model(algo: str, env, seed: int = 0, hyperparams: dict[str, Any] | None = None,
                device: str = "cpu", verbose: int = 0):
    """A fresh SB3 model on ``env`` (a gym env or SB3 VecEnv; policy from :func:`policy_name`)."""
    cls = algorithm_class(algo)
    return cls(policy_name(env.observation_space), env, seed=int(seed), device=device, verbose=verbose,
               **resolve_hyperparams(algo, hyperparams))


def set_torch_threads(n: int | None) -> None:
    """``torch.set_num_threads(n)`` unless ``n`` is None (small MLPs run fastest on one thread
    when env workers share the cores)."""
    if n is not None:
        import torch

        torch.set_num_threads(int(n))


def actor_parameters(model, include_log_std: bool = True) -> list:
    """The parameters of a PPO policy's actor: the policy MLP, the action head (and its log-std)."""
    import torch

    policy = model.policy
    params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    if include_log_std and isinstance(getattr(policy, "log_std", None), torch.nn.Parameter):
        params.append(policy.log_std)
    return params


def _copy_init(model, init, algo: str) -> None:
    """Copy the policy weights of ``init`` (an SB3 model) into ``model``."""
    if not hasattr(init, "policy"):
        raise ValueError(f"init must be a stable-baselines3 model or a .zip path, got {type(init).__name__}")
    for what, ours, theirs in (("observation", model.observation_space, init.observation_space),
                               ("action", model.action_space, init.action_space)):
        if ours != theirs:
            raise ValueError(f"init model was trained on {what} space {theirs}, but the env has {ours}")
    try:
        model.policy.load_state_dict(init.policy.state_dict())
    except RuntimeError as exc:
        raise ValueError(
            f"init model's network does not match the {algo} policy being trained "
            f"(use the same policy_kwargs/net_arch): {exc}"
        ) from exc


def progress_callback(total_timesteps: int):
    """An SB3 callback drawing one tqdm bar of ``total_timesteps`` env steps over every ``learn``
    call it is given to (SB3's own bar restarts per call and counts past its total, since a
    rollout finishes its ``n_steps · n_envs`` steps); call ``close()`` after the last one."""
    from stable_baselines3.common.callbacks import BaseCallback

    class TrainingProgress(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.total = int(total_timesteps)
            self.pbar = None

        def _on_training_start(self) -> None:
            if self.pbar is None:
                from tqdm.auto import tqdm

                self.pbar = tqdm(total=self.total, unit="steps", desc="training")

        def advance(self, k: int) -> None:
            """Count ``k`` more env steps, never past the total."""
            if self.pbar is not None:
                self.pbar.update(max(0, min(int(k), self.total - self.pbar.n)))

        def _on_step(self) -> bool:
            self.advance(self.training_env.num_envs)
            return True

        def close(self) -> None:
            if self.pbar is not None:
                self.pbar.close()

    return TrainingProgress()


def _learn(model, total_timesteps: int, vf_warmup_steps: int, callback, progress_bar: bool) -> None:
    """``model.learn``, first with the PPO actor frozen for ``vf_warmup_steps`` steps."""
    with warnings.catch_warnings():
        # the evaluation env is a DummyVecEnv beside a SubprocVecEnv on purpose (one env needs
        # no worker process); SB3 warns about the type difference, which is harmless here.
        warnings.filterwarnings("ignore", message="Training and eval env are not of the same type")
        remaining = total_timesteps
        if vf_warmup_steps:
            warm = min(vf_warmup_steps, remaining)
            actor = actor_parameters(model)
            for p in actor:
                p.requires_grad_(False)
            model.learn(warm, callback=callback, progress_bar=progress_bar)
            for p in actor:
                p.requires_grad_(True)
            if model.num_timesteps < warm:  # a callback stopped training during the warm-up
                return
            remaining -= warm
        if remaining > 0:
            model.learn(remaining, callback=callback, progress_bar=progress_bar,
                        reset_num_timesteps=not vf_warmup_steps)


def train(algo: str, env_id: str, total_timesteps: int, n_envs: int = 2, seed: int = 0,
          log_dir: str | os.PathLike = "runs/rl", config: dict[str, Any] | None = None, init=None,
          hyperparams: dict[str, Any] | None = None, eval_freq: int = 10_000,
          n_eval_episodes: int = 10, checkpoint_freq: int = 50_000, vf_warmup_steps: int = 0,
          callback_after_eval=None, vec_env: str = "subproc", torch_threads: int | None = 1,
          progress_bar: bool = True, verbose: int = 1, device: str = "cpu", frames: int | None = None):
    """Train a stable-baselines3 ``algo`` ("ppo" | "sac") on ``env_id`` and return the model.

    Args:
        algo: "ppo" or "sac" (anything else: ValueError listing the choices).
        env_id: a registered Gymnasium id, e.g. ``"bjadwa/Oncoming-v0"``.
        total_timesteps: environment steps summed over the ``n_envs`` envs.
        n_envs: parallel training envs (``SubprocVecEnv`` when > 1).
        seed: seeds the model (torch, numpy, action noise) and the envs (env ``i``: ``seed + i``;
            the evaluation env: ``seed + 10_000``), so a run is reproducible.
        log_dir: receives ``progress.csv`` and TensorBoard events, ``eval/evaluations.npz``
            (timesteps, returns, lengths, successes), ``checkpoints/``, ``best_model.zip`` and
            ``final_model.zip``.
        config: env config dict passed to ``gym.make(env_id, config=...)``.
        init: an SB3 model (e.g. from :func:`agents.bc.behaviour_clone`) or the path of a
            ``.zip`` you trust, whose policy weights initialise the new model.
        hyperparams: overrides of :data:`DEFAULT_HYPERPARAMS` (SB3 constructor keywords).
        eval_freq, n_eval_episodes: evaluate every ``eval_freq`` total steps (0 disables).
        checkpoint_freq: save a checkpoint every this many total steps (0 disables).
        vf_warmup_steps: PPO only: first train this many steps with the actor frozen, so the
            value function fits the initial policy before policy-gradient updates can erode it
            (useful with ``init``).
        callback_after_eval: an SB3 callback run after each evaluation (its ``parent`` is the
            ``EvalCallback``); returning False stops training (e.g. ``StopTrainingOnRewardThreshold``).
        vec_env: "subproc" (``SubprocVecEnv``, the default) or "dummy" (``DummyVecEnv``).
        torch_threads: ``torch.set_num_threads`` for the learner (None: leave torch's default).
            One thread is fastest for these small MLPs on a machine the env workers share.
        progress_bar: a tqdm progress bar of the env steps (:func:`progress_callback`).
        frames: observations of the last ``frames`` steps stacked (:mod:`bjadwa_env.wrappers`);
            default: the ``init`` model's (:func:`model_frames`), else 1. Saved with the model, so
            :func:`load_policy` stacks the frames again when it drives an unwrapped env.
    """
    cls = algorithm_class(algo)
    algo = algo.lower()
    if not isinstance(total_timesteps, int | np.integer) or total_timesteps < 1:
        raise ValueError(f"total_timesteps must be a positive integer, got {total_timesteps!r}")
    if vf_warmup_steps and algo != "ppo":
        raise ValueError("vf_warmup_steps applies to PPO only")
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback
    from stable_baselines3.common.logger import configure

    set_torch_threads(torch_threads)
    log_dir = Path(log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    init_name = None if init is None else (str(init) if isinstance(init, str | os.PathLike)
                                           else type(init).__name__)
    if isinstance(init, str | os.PathLike):
        init = load_policy(init, algo=algo)
    if frames is None:
        frames = model_frames(init) if init is not None else 1
    env = make_vec_env(env_id, n_envs, seed, config, monitor_dir=str(log_dir / "monitor"), vec_env=vec_env,
                       frames=frames)
    eval_env = make_vec_env(env_id, 1, seed + 10_000, config, frames=frames)
    params = resolve_hyperparams(algo, hyperparams)
    if init is not None and hasattr(init, "policy_kwargs") and "policy_kwargs" not in (hyperparams or {}):
        params["policy_kwargs"] = copy.deepcopy(init.policy_kwargs)
    model = cls(policy_name(env.observation_space), env, seed=int(seed), device=device, verbose=verbose,
                **params)
    model.bjadwa_frames = int(frames)
    if init is not None:
        _copy_init(model, init, algo)
    model.set_logger(configure(str(log_dir), ["csv", "tensorboard", "stdout"] if verbose else
                               ["csv", "tensorboard"]))
    callbacks = []
    if eval_freq:
        callbacks.append(EvalCallback(
            eval_env, n_eval_episodes=n_eval_episodes, eval_freq=max(1, eval_freq // n_envs),
            log_path=str(log_dir / "eval"), best_model_save_path=str(log_dir), deterministic=True,
            verbose=verbose, callback_after_eval=callback_after_eval,
        ))
    if checkpoint_freq:
        callbacks.append(CheckpointCallback(max(1, checkpoint_freq // n_envs),
                                            str(log_dir / "checkpoints"), name_prefix=algo))
    bar = progress_callback(int(total_timesteps)) if progress_bar else None
    if bar is not None:
        callbacks.append(bar)
    callback = CallbackList(callbacks)
    meta = {"algo": algo, "env_id": env_id, "total_timesteps": int(total_timesteps), "n_envs": n_envs,
            "seed": seed, "config": config, "init": init_name, "hyperparams": params,
            "vf_warmup_steps": vf_warmup_steps, "vec_env": vec_env, "frames": int(frames),
            "torch_threads": torch_threads, "provenance": provenance()}
    (log_dir / "run.json").write_text(json.dumps(meta, indent=2, default=str))
    try:
        _learn(model, int(total_timesteps), int(vf_warmup_steps), callback, False)
    finally:
        if bar is not None:
            bar.close()
        env.close()
        eval_env.close()
    model.save(log_dir / "final_model.zip")
    return model


def _stored_algo(path: Path) -> str | None:
    """Guess the algorithm of an SB3 zip from its JSON metadata, without unpickling anything."""
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, KeyError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path} is not a stable-baselines3 model file: {exc}") from exc
    policy = json.dumps(data.get("policy_class", {}))
    if "stable_baselines3.sac" in policy or "SACPolicy" in policy:
        return "sac"
    if "ActorCriticPolicy" in policy or "stable_baselines3.common.policies" in policy:
        return "ppo"
    return None


def load_policy(path: str | os.PathLike, env=None, algo: str | None = None, device: str = "cpu"):
    """Load a saved SB3 model from ``path`` and check it fits ``env``.

    **This unpickles the file, which runs code from it: load only files you trust.**

    Args:
        path: a ``.zip`` written by :func:`train` (or any SB3 PPO/SAC ``save``).
        env: a Gymnasium env or SB3 VecEnv (or None to skip the check). If its observation or
            action space differs from the model's, a ValueError names both spaces.
        algo: "ppo" | "sac"; read from the file's metadata when omitted.

    Returns the model (use ``model.predict(obs, deterministic=True)``; call
    ``model.set_env(...)`` to train it further). A model trained on stacked frames
    (:func:`model_frames` > 1) given an env without them comes back wrapped in
    :class:`agents.policies.FrameStackPolicy`, which stacks the env's observations itself; a
    categorical clone (action space ``MultiDiscrete([speeds, steers])``) given a continuous bjadwa
    env comes back wrapped in :class:`agents.policies.GridCommandPolicy`, which returns the env's
    continuous action of its grid command.
    """
    path = Path(path)
    if not path.exists() and path.with_suffix(".zip").exists():
        path = path.with_suffix(".zip")
    if not path.is_file():
        raise ValueError(f"model file not found: {path}")
    algo = algo or _stored_algo(path)
    if algo is None:
        raise ValueError(f"{path}: cannot tell the algorithm from the file; pass algo= "
                         f"({', '.join(sorted(ALGORITHMS))})")
    model = algorithm_class(algo).load(path, device=device)
    if env is None:
        return model
    return policy_for_env(model, env, str(path))


def policy_for_env(model: Any, env: Any, label: str = "the model") -> Any:
    """``model`` (an SB3 model) ready to drive ``env``: as it is, or wrapped in
    :class:`agents.policies.FrameStackPolicy` (trained on stacked frames, env without them) and/or
    :class:`agents.policies.GridCommandPolicy` (categorical clone, continuous env), as
    :func:`load_policy` returns it. A space that differs otherwise is a ValueError naming ``label``
    and both spaces."""
    frames = model_frames(model)
    stack = False
    if frames > 1 and model.observation_space != env.observation_space:
        from bjadwa_env.wrappers import stacked_space

        try:
            stack = stacked_space(env.observation_space, frames) == model.observation_space
        except ValueError:
            stack = False
    from agents.policies import command_grid

    grid = command_grid(model.action_space, env) is not None
    for what, theirs, ours in (("observation", model.observation_space, env.observation_space),
                               ("action", model.action_space, env.action_space)):
        if theirs != ours and not (stack and what == "observation") and not (grid and what == "action"):
            extra = f" ({frames} stacked frames)" if frames > 1 and what == "observation" else ""
            raise ValueError(f"{label}: the model was trained on {what} space {theirs}{extra}, "
                             f"but the env has {what} space {ours}")
    policy = model
    if stack:
        from agents.policies import FrameStackPolicy

        policy = FrameStackPolicy(model, env.observation_space)
    if grid:
        from agents.policies import GridCommandPolicy

        policy = GridCommandPolicy(policy, env)
    return policy


def read_learning_curve(log_dir: str | os.PathLike) -> dict[str, np.ndarray]:
    """The evaluation curve of a :func:`train` run: timesteps, mean return, success rate, length.

    Read from ``eval/evaluations.npz`` (written by SB3's ``EvalCallback``); the success rate is
    NaN where the env reported no ``is_success``.
    """
    path = Path(log_dir) / "eval" / "evaluations.npz"
    if not path.is_file():
        raise ValueError(f"no evaluation log at {path} (was eval_freq > 0?)")
    with np.load(path, allow_pickle=False) as data:
        timesteps = data["timesteps"].astype(np.int64)
        results = data["results"].astype(float)
        lengths = data["ep_lengths"].astype(float)
        successes = data["successes"].astype(float) if "successes" in data.files else None
    if successes is not None and successes.size:
        success = successes.mean(axis=1)
    else:
        success = np.full(len(timesteps), np.nan)
    return {"timesteps": timesteps, "mean_return": results.mean(axis=1), "std_return": results.std(axis=1),
            "success_rate": success, "mean_length": lengths.mean(axis=1)}


def plot_learning_curves(runs: dict[str, str | os.PathLike], path: str | os.PathLike | None = None,
                         references: dict[str, float] | None = None, title: str = ""):
    """Plot evaluation success rate and mean return against steps for several runs.

    Args:
        runs: label -> log_dir of a :func:`train` run.
        path: save the figure there (PNG) when given.
        references: label -> success rate drawn as a horizontal line (e.g. the expert's).
    Returns the matplotlib figure.
    """
    import matplotlib.pyplot as plt

    fig, (ax_s, ax_r) = plt.subplots(1, 2, figsize=(10, 3.6))
    for label, log_dir in runs.items():
        curve = read_learning_curve(log_dir)
        ax_s.plot(curve["timesteps"], curve["success_rate"], marker=".", label=label)
        ax_r.plot(curve["timesteps"], curve["mean_return"], marker=".", label=label)
        ax_r.fill_between(curve["timesteps"], curve["mean_return"] - curve["std_return"],
                          curve["mean_return"] + curve["std_return"], alpha=0.15)
    for i, (label, value) in enumerate((references or {}).items()):
        ax_s.axhline(value, linestyle="--", color=f"C{len(runs) + i}", label=label)
    ax_s.set(xlabel="environment steps", ylabel="evaluation success rate", ylim=(-0.03, 1.03))
    ax_r.set(xlabel="environment steps", ylabel="evaluation return (mean ± std)")
    for ax in (ax_s, ax_r):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
    return fig
