"""PPO on RLlib's current API stack (RLModule, Learner, EnvRunner) against the bjadwa envs, and the
trained policy as an SB3-style ``predict`` for :mod:`agents.evaluation`.

:func:`train_rllib` registers the env with ``ray.tune.registry.register_env`` around
``gym.make(env_id, config=...)`` (:func:`agents.envs.make_env`), runs PPO iterations on
``num_env_runners`` EnvRunner actors (0: sampling in this process) until ``timesteps`` env steps are
sampled, and writes under ``log_dir``:

* ``checkpoint_NNNNNN/`` — RLlib Algorithm checkpoints (``Algorithm.save_to_path``), each with
  ``bjadwa_policy.npz``: the RLModule's weights as plain arrays;
* ``bjadwa_rllib.json`` — the run (env, config, seed, hyperparameters, model config, the latest
  checkpoint) and ``progress.csv`` — one row per iteration.

:class:`RLlibPolicy` (:func:`load_rllib_policy`) rebuilds the RLModule from the JSON and the
``.npz`` — no pickle is read, so loading runs no code from the files — and acts deterministically
(the mean of PPO's Gaussian, clipped to the action space). RLlib's own checkpoint files (pickles)
are there to resume training with ``Algorithm.from_checkpoint``; only resume from checkpoints you
trust.

**Seeds.** ``seed`` goes to ``config.debugging(seed=...)``: RLlib seeds torch, numpy and Python's
``random`` in every EnvRunner and Learner and resets each EnvRunner's envs with a seed derived
from it and the runner's index, so a run with the same seed, env config, hyperparameters and
``num_env_runners`` samples the same first episodes and initialises the same network.
"""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

#: the algorithms this module trains on RLlib
RLLIB_ALGORITHMS = ("ppo",)
#: run description written beside the checkpoints (what :func:`load_rllib_policy` reads)
RUN_FILE = "bjadwa_rllib.json"
#: the RLModule's weights in each checkpoint folder (plain arrays, loads without unpickling)
WEIGHTS_FILE = "bjadwa_policy.npz"
#: seconds PPO waits for each EnvRunner's samples in an iteration. RLlib's default (60 s) silently
#: discards the samples of a runner that is slower (a loaded machine, numba compiling in a fresh
#: runner), which changes the batch and can leave an iteration with no samples at all
SAMPLE_TIMEOUT_S = 600.0
#: PPO hyperparameters unless overridden: those of the SB3 PPO (:data:`agents.training.DEFAULT_HYPERPARAMS`)
#: in RLlib's names: rollout of 2048 env steps per iteration, 10 epochs of 256-step minibatches
DEFAULT_PPO: dict[str, Any] = {
    "train_batch_size_per_learner": 2048,
    "minibatch_size": 256,
    "num_epochs": 10,
    "lr": 3e-4,
    "gamma": 0.99,
    "lambda_": 0.95,
    "clip_param": 0.2,
    "entropy_coeff": 0.0,
    "vf_clip_param": math.inf,
}
#: the RLModule's network (``DefaultModelConfig``): two hidden layers of 128, tanh, separate
#: policy and value networks, as the SB3 policy
DEFAULT_MODEL: dict[str, Any] = {"fcnet_hiddens": [128, 128], "fcnet_activation": "tanh",
                                 "vf_share_layers": False}


def env_name(env_id: str) -> str:
    """The name ``env_id`` is registered under with Ray Tune's registry."""
    return f"bjadwa-rllib:{env_id}"


def _env_creator(env_context: Any) -> Any:
    """The RLlib env creator: ``gym.make(env_id, config=...)`` from the EnvContext."""
    from agents.envs import make_env

    return make_env(env_context["env_id"], env_context.get("config"))


def register(env_id: str) -> str:
    """Register ``env_id`` with ``ray.tune.registry.register_env``; return its registered name."""
    from ray.tune.registry import register_env

    name = env_name(env_id)
    register_env(name, _env_creator)
    return name


def ppo_config(env_id: str, config: dict[str, Any] | None = None, num_env_runners: int = 1,
               seed: int = 0, hyperparams: dict[str, Any] | None = None,
               model: dict[str, Any] | None = None, num_envs_per_env_runner: int = 1) -> Any:
    """The ``PPOConfig`` of a run (current API stack: one local Learner, ``num_env_runners``
    EnvRunners of ``num_envs_per_env_runner`` envs each)."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    known = set(DEFAULT_PPO) | {"grad_clip", "vf_loss_coeff", "kl_coeff", "use_kl_loss", "kl_target"}
    unknown = set(hyperparams or {}) - known
    if unknown:
        raise ValueError(f"unknown RLlib PPO hyperparameters {sorted(unknown)}; known: {sorted(known)}")
    training = DEFAULT_PPO | (hyperparams or {})
    return (
        PPOConfig()
        .api_stack(enable_rl_module_and_learner=True, enable_env_runner_and_connector_v2=True)
        .environment(register(env_id), env_config={"env_id": env_id, "config": config})
        .framework("torch")
        .env_runners(num_env_runners=int(num_env_runners),
                     num_envs_per_env_runner=int(num_envs_per_env_runner), num_cpus_per_env_runner=1,
                     gym_env_vectorize_mode="sync", sample_timeout_s=SAMPLE_TIMEOUT_S)
        .learners(num_learners=0)
        .training(**training)
        .rl_module(model_config=DefaultModelConfig(**(DEFAULT_MODEL | (model or {}))))
        .debugging(seed=int(seed), log_level="ERROR")
        .reporting(metrics_num_episodes_for_smoothing=20)
    )


def _metrics(result: dict[str, Any]) -> dict[str, float]:
    """One progress row from an ``Algorithm.train()`` result."""
    runners = result.get("env_runners", {})
    learner = result.get("learners", {}).get("default_policy", {})

    def num(d: dict[str, Any], key: str) -> float:
        v = d.get(key, math.nan)
        return float(v) if isinstance(v, (int, float, np.floating, np.integer)) else math.nan

    return {"iteration": int(result.get("training_iteration", 0)),
            "env_steps": int(np.nan_to_num(num(runners, "num_env_steps_sampled_lifetime"))),
            "episodes": int(np.nan_to_num(num(runners, "num_episodes_lifetime"))),
            "episode_return_mean": num(runners, "episode_return_mean"),
            "episode_len_mean": num(runners, "episode_len_mean"),
            "policy_loss": num(learner, "policy_loss"),
            "vf_loss": num(learner, "vf_loss"),
            "entropy": num(learner, "entropy"),
            "sample_s": num(result.get("timers", {}), "env_runner_sampling_timer"),
            "learn_s": num(result.get("timers", {}), "learner_update_timer"),
            "time_s": float(result.get("time_total_s", math.nan))}


def save_checkpoint(algo: Any, log_dir: Path, run: dict[str, Any]) -> Path:
    """An RLlib Algorithm checkpoint plus :data:`WEIGHTS_FILE`, and :data:`RUN_FILE` naming it."""
    ckpt = log_dir / f"checkpoint_{algo.iteration:06d}"
    algo.save_to_path(str(ckpt.resolve()))
    from ray.rllib.core import DEFAULT_MODULE_ID

    # the Learner's module (the trained weights, policy and value networks)
    weights = algo.learner_group.get_weights([DEFAULT_MODULE_ID])[DEFAULT_MODULE_ID]
    np.savez(ckpt / WEIGHTS_FILE, **{k: np.asarray(v) for k, v in weights.items()})
    run["checkpoint"] = ckpt.name
    run["checkpoints"] = sorted({*run.get("checkpoints", []), ckpt.name})
    (log_dir / RUN_FILE).write_text(json.dumps(run, indent=2, default=str))
    return ckpt


def train_rllib(env_id: str, timesteps: int, num_env_runners: int = 1, seed: int = 0,
                log_dir: str | Path = "runs/rllib-ppo", config: dict[str, Any] | None = None,
                algo: str = "ppo", hyperparams: dict[str, Any] | None = None,
                model: dict[str, Any] | None = None, address: str | None = None,
                checkpoint_every: int = 10, num_envs_per_env_runner: int = 1,
                verbose: int = 1) -> dict[str, Any]:
    """Train ``algo`` (PPO) on RLlib until ``timesteps`` env steps are sampled; checkpoints every
    ``checkpoint_every`` iterations and at the end under ``log_dir`` (see the module docstring).

    Ray: a local instance unless ``address`` (or ``RAY_ADDRESS``) names a cluster
    (:func:`agents.distributed.init_ray`). Returns the run description (also in
    ``log_dir/bjadwa_rllib.json``) with the progress rows and the measured env steps per second.
    """
    from agents.distributed import init_ray
    from agents.envs import make_env

    if algo not in RLLIB_ALGORITHMS:
        raise ValueError(f"RLlib engine: unknown algo {algo!r}; choose from {', '.join(RLLIB_ALGORITHMS)}")
    for name, value, low in (("timesteps", timesteps, 1), ("num_env_runners", num_env_runners, 0),
                             ("checkpoint_every", checkpoint_every, 1),
                             ("num_envs_per_env_runner", num_envs_per_env_runner, 1)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    make_env(env_id, config).close()  # unknown id or bad config: ValueError before Ray starts
    hyperparams = dict(hyperparams or {})
    batch = int(hyperparams.get("train_batch_size_per_learner", DEFAULT_PPO["train_batch_size_per_learner"]))
    if timesteps < batch:  # a short run is one iteration of `timesteps` steps
        hyperparams["train_batch_size_per_learner"] = int(timesteps)
        hyperparams["minibatch_size"] = min(int(hyperparams.get("minibatch_size", 256)), int(timesteps))
    ray = init_ray(address)
    log_dir = Path(log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    cfg = ppo_config(env_id, config, num_env_runners, seed, hyperparams, model, num_envs_per_env_runner)
    run: dict[str, Any] = {
        "engine": "rllib", "algo": algo, "env_id": env_id, "config": config, "seed": int(seed),
        "timesteps": int(timesteps), "num_env_runners": int(num_env_runners),
        "num_envs_per_env_runner": int(num_envs_per_env_runner),
        "hyperparams": DEFAULT_PPO | hyperparams, "model": DEFAULT_MODEL | (model or {}),
        "ray_version": ray.__version__, "address": address,
        "observation_space": None, "action_space": None,
    }
    t_build = time.perf_counter()
    algorithm = cfg.build_algo()
    build_s = time.perf_counter() - t_build
    progress: list[dict[str, float]] = []
    try:
        module = algorithm.get_module()
        run["observation_space"] = _space_json(module.observation_space)
        run["action_space"] = _space_json(module.action_space)
        t0 = time.perf_counter()
        while not progress or progress[-1]["env_steps"] < timesteps:
            row = _metrics(algorithm.train())
            row["wall_s"] = time.perf_counter() - t0
            if row["env_steps"] <= (progress[-1]["env_steps"] if progress else 0):
                raise RuntimeError(f"RLlib iteration {row['iteration']} sampled no env steps: no env runner "
                                   f"returned its samples within sample_timeout_s={SAMPLE_TIMEOUT_S:g} s")
            progress.append(row)
            if verbose:
                print(f"iteration {row['iteration']}: {row['env_steps']} env steps, return "
                      f"{row['episode_return_mean']:.2f}, {row['env_steps'] / row['wall_s']:.0f} steps/s",
                      flush=True)
            if row["iteration"] % checkpoint_every == 0:
                save_checkpoint(algorithm, log_dir, run | {"progress": progress})
        wall = time.perf_counter() - t0
        run |= {"progress": progress, "build_s": build_s, "train_s": wall,
                "env_steps": progress[-1]["env_steps"],
                "env_steps_per_s": progress[-1]["env_steps"] / wall if wall > 0 else math.nan}
        if progress[-1]["iteration"] % checkpoint_every:
            save_checkpoint(algorithm, log_dir, run)
        else:
            (log_dir / RUN_FILE).write_text(json.dumps(run, indent=2, default=str))
        _write_progress(log_dir / "progress.csv", progress)
    finally:
        algorithm.stop()
    return run


def _write_progress(path: Path, rows: list[dict[str, float]]) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def _space_json(space: Any) -> dict[str, Any]:
    """A ``Box`` as JSON (shape, bounds, dtype): the only spaces the bjadwa envs give PPO here."""
    from gymnasium import spaces

    if not isinstance(space, spaces.Box):
        raise ValueError(f"the RLlib engine supports Box observation and action spaces, got {space}")
    return {"shape": list(space.shape), "low": space.low.tolist(), "high": space.high.tolist(),
            "dtype": str(space.dtype)}


def _space(spec: dict[str, Any]) -> Any:
    from gymnasium import spaces

    dtype = np.dtype(spec["dtype"])
    return spaces.Box(np.asarray(spec["low"], dtype=dtype), np.asarray(spec["high"], dtype=dtype),
                      shape=tuple(spec["shape"]), dtype=dtype)


def is_rllib_run(path: str | Path) -> bool:
    """``path`` is a run folder of :func:`train_rllib` (has :data:`RUN_FILE`) or one of its
    checkpoint folders (has :data:`WEIGHTS_FILE` and its parent the run file)."""
    p = Path(path)
    return p.is_dir() and ((p / RUN_FILE).is_file() or ((p / WEIGHTS_FILE).is_file()
                                                         and (p.parent / RUN_FILE).is_file()))


class RLlibPolicy:
    """A trained RLlib PPO RLModule with SB3's ``predict`` for one env (unbatched observations):
    the deterministic action is the Gaussian's mean, clipped to the action space."""

    def __init__(self, module: Any, run: dict[str, Any], checkpoint: Path) -> None:
        self.module = module
        self.run = run
        self.checkpoint = checkpoint
        self.observation_space = module.observation_space
        self.action_space = module.action_space
        self._dist_cls = module.get_inference_action_dist_cls()

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        import torch

        obs = torch.as_tensor(np.asarray(observation, dtype=np.float32).reshape(1, -1))
        with torch.no_grad():
            out = self.module.forward_inference({"obs": obs})
            dist = self._dist_cls.from_logits(out["action_dist_inputs"])
            action = (dist.to_deterministic() if deterministic else dist).sample()
        action = action.numpy().reshape(self.action_space.shape)
        return np.clip(action, self.action_space.low, self.action_space.high).astype(np.float32), state


def load_rllib_policy(path: str | Path, env: Any = None) -> RLlibPolicy:
    """The policy of a :func:`train_rllib` run folder (its latest checkpoint) or of one checkpoint
    folder in it, rebuilt from :data:`RUN_FILE` and :data:`WEIGHTS_FILE` (no pickle is read).
    ``env``, if given, must have the observation and action spaces the policy was trained on."""
    p = Path(path)
    if not is_rllib_run(p):
        raise ValueError(f"{str(path)!r} is not an RLlib run or checkpoint folder (no {RUN_FILE})")
    run_dir = p if (p / RUN_FILE).is_file() else p.parent
    try:
        run = json.loads((run_dir / RUN_FILE).read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{run_dir / RUN_FILE}: not valid JSON ({exc})") from exc
    ckpt = p if (p / WEIGHTS_FILE).is_file() else run_dir / str(run.get("checkpoint", ""))
    if not (ckpt / WEIGHTS_FILE).is_file():
        raise ValueError(f"{run_dir}: checkpoint {run.get('checkpoint')!r} has no {WEIGHTS_FILE}")
    try:
        from ray.rllib.algorithms.ppo.ppo_catalog import PPOCatalog
        from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import DefaultPPOTorchRLModule
        from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    except ImportError as exc:
        from agents.distributed import PIP_HINT, MissingExtra

        raise MissingExtra(f"loading the RLlib policy {str(path)!r} needs the distributed extra: "
                           f"{PIP_HINT}") from exc
    obs_space, act_space = _space(run["observation_space"]), _space(run["action_space"])
    if env is not None and (env.observation_space.shape != obs_space.shape
                            or env.action_space.shape != act_space.shape):
        raise ValueError(f"RLlib policy {str(path)!r} was trained on observations {obs_space.shape} and "
                         f"actions {act_space.shape}, but the env has {env.observation_space.shape} and "
                         f"{env.action_space.shape}")
    module = DefaultPPOTorchRLModule(observation_space=obs_space, action_space=act_space,
                                     inference_only=False, model_config=DefaultModelConfig(**run["model"]),
                                     catalog_class=PPOCatalog)
    with np.load(ckpt / WEIGHTS_FILE, allow_pickle=False) as data:
        state = {k: data[k] for k in data.files}
    missing = set(module.state_dict()) - set(state)
    if missing:
        raise ValueError(f"{ckpt / WEIGHTS_FILE}: missing weights {sorted(missing)}")
    module.set_state(state)
    module.eval()
    return RLlibPolicy(module, run, ckpt)
