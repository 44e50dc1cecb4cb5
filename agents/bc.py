"""Behaviour cloning from demonstrations into a stable-baselines3 policy network.

:func:`behaviour_clone` trains the SB3 policy network in plain torch (the ``imitation`` package
pins Gymnasium 0.29 / SB3 2.2 and does not install beside current versions), as its
:class:`BCOptions` say:

* PPO: the Gaussian policy's mean by mean-squared error (``loss="mse"``, then the log-std is
  set to ``log_std_init``) or the mean and log-std together by negative log-likelihood
  (``loss="nll"``); the value head is regressed on the demonstrations' discounted returns-to-go,
  so PPO fine-tuning (``train("ppo", ..., init=model)``) starts with a critic that fits the
  cloned policy instead of one that would drive large, destructive first updates.
* SAC: the squashed actor's deterministic action by MSE, or its log-likelihood.

Episodes, not steps, are held out for validation, so the validation loss measures
generalisation to unseen episodes; the weights of the epoch with the lowest validation loss are
kept, and the loss history is returned on ``model.bc_history``. :func:`clone_success` measures
a clone driving alone.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.demonstrations import Demonstrations, obs_len, obs_shapes, obs_take, space_shapes
from agents.envs import make_env
from agents.options import is_int, resolve
from agents.training import ALGORITHMS, actor_parameters, build_model, set_torch_threads

#: behaviour-cloning losses: deterministic action by mean-squared error or absolute error, or the
#: Gaussian's negative log-likelihood (mean and std); "ce": the cross-entropy of a categorical clone's
#: grid labels (``BCOptions.action_grid``)
BC_LOSSES = ("mse", "l1", "nll", "ce")


@dataclass(frozen=True)
class BCOptions:
    """How :func:`behaviour_clone` trains; every field is checked on construction (a
    ``ValueError`` naming it). :meth:`replace` gives a copy with some fields changed.

    Attributes:
        algo: "ppo" | "sac" (the model type returned; use the same for ``train(init=...)``).
        epochs: passes over the training episodes (Adam, minibatches of ``batch_size``).
        batch_size: minibatch size (steps).
        learning_rate: Adam's step size.
        held_out: fraction of episodes held out for the validation loss, in [0, 1) (0: none; the
            last epoch is kept).
        loss: "mse" (the action mean; the robust default), "l1" (the conditional median), "nll"
            (mean and std jointly) or "ce" (with ``action_grid``).
        log_std_init: PPO with ``loss="mse"``: the log-std set after cloning (−1.6 ≈ σ 0.2 in
            the [-1, 1] action units), small enough that fine-tuning starts near the clone.
        value_pretrain: PPO: also fit the value head to discounted returns-to-go (γ of the model).
        keyframe_weight: weight each sample by ``1 + keyframe_weight · Σ|a_t − a_{t−1}|`` (the
            expert's action change since its previous step;
            :meth:`agents.demonstrations.Demonstrations.keyframe_weights`), so the rare steps where
            the expert changes its mind — stop for traffic, go into a gap — weigh more than the long
            stretches of steady driving or waiting (keyframe weighting, Wen et al. 2021, against the
            "copycat" inertia of plain cloning); 0 = none.
        hyperparams: SB3 constructor overrides (e.g. ``policy_kwargs``), as in :func:`agents.train`.
        action_grid: ``(speeds, steers)``: clone a *categorical* policy instead — a PPO model with
            action space ``MultiDiscrete([speeds, steers])`` (even grids over the vehicle's speed
            and steering ranges, :class:`bjadwa_env.action.MultiDiscreteAction`) trained by
            cross-entropy (``loss`` "ce"; the default "mse" is read as "ce") on the grid command
            nearest to each expert action. Where the expert's speed is bimodal given the
            observation (wait for traffic or go into the gap), the mode of a categorical picks one
            instead of regressing to "half speed into the gap". The env stays continuous: the model
            drives it through :class:`agents.policies.GridCommandPolicy`, which ``load_policy``,
            ``evaluate``/``compare``, DAgger and :func:`clone_success` apply by themselves.
        bound_labels: PPO with ``loss="mse"``/``"l1"``: a label at the action space's bound (the
            expert's full stop, full throttle, full lock) is fitted one-sided, so the mean may go
            beyond it (the env clips it to the same command) instead of regressing to just inside
            it (:func:`_bound_error`); False: the plain two-sided fit.
        patience: stop once the validation loss has not improved for this many epochs (early
            stopping; the best epoch's weights are kept either way); None: run all ``epochs``.
        torch_threads: ``torch.set_num_threads`` (None: torch's default).
        device: the torch device of the model.
        verbose: print each epoch's losses.
    """

    algo: str = "ppo"
    epochs: int = 50
    batch_size: int = 256
    learning_rate: float = 1e-3
    held_out: float = 0.1
    loss: str = "mse"
    log_std_init: float = -1.6
    value_pretrain: bool = True
    keyframe_weight: float = 0.0
    hyperparams: dict[str, Any] | None = None
    action_grid: tuple[int, int] | None = None
    bound_labels: bool = False
    patience: int | None = None
    torch_threads: int | None = 1
    device: str = "cpu"
    verbose: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.algo, str) or self.algo.lower() not in ALGORITHMS:
            raise ValueError(f"unknown algo {self.algo!r}: choose one of {', '.join(sorted(ALGORITHMS))}")
        object.__setattr__(self, "algo", self.algo.lower())
        if self.loss not in BC_LOSSES:
            raise ValueError(f"unknown loss {self.loss!r}: choose one of {', '.join(BC_LOSSES)}")
        if not is_int(self.epochs) or self.epochs < 1:
            raise ValueError(f"epochs must be a positive integer, got {self.epochs!r}")
        if not is_int(self.batch_size) or self.batch_size < 1:
            raise ValueError(f"batch_size must be a positive integer, got {self.batch_size!r}")
        if not (np.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ValueError(f"learning_rate must be > 0, got {self.learning_rate!r}")
        if not 0.0 <= self.held_out < 1.0:
            raise ValueError(f"held_out must be in [0, 1), got {self.held_out}")
        if self.action_grid is not None:
            if self.algo != "ppo":
                raise ValueError(f"action_grid needs algo 'ppo' (a categorical policy), got {self.algo!r}")
            if self.loss not in ("mse", "ce"):
                raise ValueError(f"action_grid clones by cross-entropy: loss must be 'ce', got {self.loss!r}")
            try:
                _speeds, _steers = self.action_grid
            except (TypeError, ValueError) as exc:
                raise ValueError(f"action_grid must be (speeds, steers), got {self.action_grid!r}") from exc
        elif self.loss == "ce":
            raise ValueError("loss 'ce' needs action_grid=(speeds, steers)")
        if not (np.isfinite(self.keyframe_weight) and self.keyframe_weight >= 0):
            raise ValueError(f"keyframe_weight must be >= 0, got {self.keyframe_weight!r}")
        if self.patience is not None and (not is_int(self.patience) or self.patience < 1):
            raise ValueError(f"patience must be a positive integer or None, got {self.patience!r}")
        if self.bound_labels and (self.algo != "ppo" or self.effective_loss == "nll"):
            raise ValueError(f"bound_labels needs algo='ppo' with loss 'mse' or 'l1', got {self.algo!r}, "
                             f"{self.effective_loss!r}")
        if self.torch_threads is not None and (not is_int(self.torch_threads) or self.torch_threads < 1):
            raise ValueError(f"torch_threads must be a positive integer or None, got {self.torch_threads!r}")

    @property
    def effective_loss(self) -> str:
        """The loss trained: "ce" for a categorical clone (``action_grid``), else ``loss``."""
        return "ce" if self.action_grid is not None else self.loss

    def replace(self, **changes: Any) -> BCOptions:
        """A copy with ``changes`` (field names; anything else is a ``ValueError`` naming it)."""
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise ValueError(f"unknown behaviour-cloning option(s) {', '.join(map(repr, unknown))}; "
                             f"BCOptions has {', '.join(f.name for f in dataclasses.fields(self))}")
        return dataclasses.replace(self, **changes) if changes else self


def _bc_loss(model, algo: str, loss: str, obs, actions, weights=None, bounds=None):
    """Imitation loss of the SB3 policy on (obs, expert actions): the mean over the batch, or the
    ``weights``-weighted mean. ``bounds``: the action space's ``(low, high)`` tensors, for the
    one-sided fit of labels at a bound (:func:`_bound_error`)."""
    policy = model.policy
    if algo == "ppo":
        dist = policy.get_distribution(obs)
        per_sample = (-dist.log_prob(actions) if loss in ("nll", "ce")
                      else _point_loss(loss, dist.distribution.mean, actions, bounds))
    else:
        actor = policy.actor
        if loss == "nll":
            mean, log_std, kwargs = actor.get_action_dist_params(obs)
            dist = actor.action_dist.proba_distribution(mean, log_std, **kwargs)
            per_sample = -dist.log_prob(actions.clamp(-0.999, 0.999))
        else:
            per_sample = _point_loss(loss, actor(obs, deterministic=True), actions)
    return per_sample.mean() if weights is None else (per_sample * weights).sum() / weights.sum()


def _point_loss(loss: str, predicted, actions, bounds=None):
    """Per-sample deterministic-action loss: "mse" fits the conditional mean of the expert's
    actions, "l1" their conditional median (which, where the expert's choice is bimodal, stays
    with the more frequent mode instead of averaging the two)."""
    err = predicted - actions if bounds is None else _bound_error(predicted, actions, *bounds)
    return (err.abs() if loss == "l1" else err ** 2).mean(dim=-1)


def _bound_error(predicted, actions, low, high):
    """``predicted − actions``, except that a label at the action space's bound is fitted one-sided:
    a prediction beyond that bound has no error, since the env clips it to the same command (the
    expert's full stop is ``a_v = −1``; a clone fitted to it two-sided regresses to just inside,
    a slow creep into the traffic, instead of standing)."""
    import torch

    err = predicted - actions
    at_low, at_high = actions <= low + 1e-6, actions >= high - 1e-6
    err = torch.where(at_low, err.clamp(min=0.0), err)
    return torch.where(at_high, err.clamp(max=0.0), err)


def _value_loss(model, obs, targets):
    import torch

    return torch.mean((model.policy.predict_values(obs).flatten() - targets) ** 2)


def behaviour_clone(demos: Demonstrations | str | os.PathLike, options: BCOptions | None = None, *,
                    seed: int = 0, env=None, **changes: Any):
    """Train an SB3 policy network to imitate ``demos`` as ``options`` say; return the SB3 model.

    Args:
        demos: :class:`~agents.demonstrations.Demonstrations` or the path of a saved ``.npz``.
        options: :class:`BCOptions` (default: ``BCOptions()``).
        seed: seeds the network's initialisation, the minibatches and the held-out split.
        env: the env giving the spaces (default: ``gym.make(demos.env_id, config=demos.config)``).
        changes: :class:`BCOptions` fields to change (``behaviour_clone(demos, epochs=3)`` is
            ``behaviour_clone(demos, BCOptions(epochs=3))``).

    The model has ``model.bc_history``: per-epoch ``train_loss``, ``val_loss`` (NaN without a
    held-out set), ``val_action_mse`` (deterministic actions against the expert's),
    ``best_epoch``, and ``value_loss`` when the value head was fitted.
    """
    return _clone(demos, resolve(options, BCOptions, changes), seed, env)


def _clone(demos: Demonstrations | str | os.PathLike, opts: BCOptions, seed: int, env):
    import torch

    if isinstance(demos, str | os.PathLike):
        demos = Demonstrations.load(demos)
    algo, loss, grid = opts.algo, opts.effective_loss, None
    set_torch_threads(opts.torch_threads)
    torch.manual_seed(int(seed))
    own_env = env is None
    env = make_env(demos.env_id, demos.config, demos.frames) if own_env else env
    if opts.action_grid is not None:
        from agents.policies import command_grid, grid_command_env

        speeds, steers = opts.action_grid
        env = grid_command_env(env, speeds, steers)
        grid = command_grid(env.action_space, env.env)
    try:
        model = build_model(algo, env, seed=seed, hyperparams=opts.hyperparams, device=opts.device)
    finally:
        if own_env:
            env.close()
    if obs_shapes(demos.observations) != space_shapes(model.observation_space):
        raise ValueError(f"demonstrations have observations of shape {obs_shapes(demos.observations)}, "
                         f"but the env's observation space is {model.observation_space}")
    if demos.actions.shape[1:] != model.action_space.shape:
        raise ValueError(f"demonstrations have actions of shape {demos.actions.shape[1:]}, "
                         f"but the env's action space is {model.action_space}")
    train_demos, val_demos = demos.split(opts.held_out, seed) if opts.held_out > 0 else (demos, None)
    if val_demos is not None and val_demos.n_episodes == 0:
        val_demos = None
    policy = model.policy
    policy.set_training_mode(True)
    dev = policy.device

    def tensors(d: Demonstrations):
        # SAC's squashed actor works in [-1, 1]: scale the expert's actions into those units
        actions = policy.scale_action(d.actions) if algo == "sac" else d.actions
        weights = d.keyframe_weights(opts.keyframe_weight) if opts.keyframe_weight else None
        if d.weights is not None:
            weights = d.weights if weights is None else weights * d.weights
        if grid is not None:  # the grid command nearest to each expert action: the class label
            return (policy.obs_to_tensor(d.observations)[0],
                    torch.as_tensor(grid.labels(d.actions), dtype=torch.long, device=dev),
                    None if weights is None else torch.as_tensor(weights, dtype=torch.float32, device=dev))
        return (policy.obs_to_tensor(d.observations)[0],
                torch.as_tensor(actions, dtype=torch.float32, device=dev),
                None if weights is None else torch.as_tensor(weights, dtype=torch.float32, device=dev))

    bounds = None
    if opts.bound_labels:
        bounds = tuple(torch.as_tensor(b, dtype=torch.float32, device=dev)
                       for b in (model.action_space.low, model.action_space.high))
    obs_t, act_t, w_t = tensors(train_demos)
    val = tensors(val_demos) if val_demos is not None and val_demos.n_steps else None
    if algo == "ppo":
        actor_params = actor_parameters(model, include_log_std=loss == "nll")
    else:
        actor_params = list(policy.actor.parameters())
    optimiser = torch.optim.Adam(actor_params, lr=opts.learning_rate)
    gen = torch.Generator().manual_seed(int(seed))
    history: dict[str, Any] = {"train_loss": [], "val_loss": [], "val_action_mse": [], "loss": loss,
                               "n_train_steps": obs_len(obs_t),
                               "n_val_steps": 0 if val is None else obs_len(val[0])}

    def evaluate_split(obs, act, weights) -> tuple[float, float]:
        """(validation loss, MSE of the deterministic env actions against the expert's)."""
        with torch.no_grad():
            l_val = float(_bc_loss(model, algo, loss, obs, act, weights, bounds))
        pred, _ = model.predict(val_demos.observations, deterministic=True)
        if grid is not None:
            pred = grid.continuous_actions(pred)
        return l_val, float(np.mean((pred - val_demos.actions) ** 2))

    epochs, batch_size = int(opts.epochs), opts.batch_size
    best, best_state = np.inf, None
    for epoch in range(epochs):
        perm = torch.randperm(obs_len(obs_t), generator=gen)
        total, count = 0.0, 0
        for i in range(0, len(perm), batch_size):
            idx = perm[i:i + batch_size]
            batch_loss = _bc_loss(model, algo, loss, obs_take(obs_t, idx), act_t[idx],
                                  None if w_t is None else w_t[idx], bounds)
            optimiser.zero_grad()
            batch_loss.backward()
            optimiser.step()
            total += float(batch_loss.detach()) * len(idx)
            count += len(idx)
        history["train_loss"].append(total / count)
        if val is not None:
            l_val, mse = evaluate_split(*val)
        else:
            l_val, mse = float("nan"), float("nan")
        history["val_loss"].append(l_val)
        history["val_action_mse"].append(mse)
        score = l_val if val is not None else -epoch
        if score < best:
            best, history["best_epoch"] = score, epoch
            best_state = {k: v.detach().clone() for k, v in policy.state_dict().items()}
        if opts.verbose:
            print(f"BC epoch {epoch + 1}/{epochs}: train {history['train_loss'][-1]:.5f} val {l_val:.5f}")
        if opts.patience is not None and val is not None and epoch - history["best_epoch"] >= opts.patience:
            break
    policy.load_state_dict(best_state)
    if algo == "ppo" and loss not in ("nll", "ce"):
        with torch.no_grad():
            policy.log_std.fill_(float(opts.log_std_init))
    if algo == "ppo" and opts.value_pretrain:
        history["value_loss"] = _pretrain_value(model, train_demos, epochs, batch_size, opts.learning_rate,
                                                gen)
    policy.set_training_mode(False)
    model.bc_history = history
    model.bjadwa_frames = int(demos.frames)
    if grid is not None:
        model.bjadwa_action_grid = (len(grid.speeds), len(grid.steers))
    return model


def _pretrain_value(model, demos: Demonstrations, epochs: int, batch_size: int, learning_rate: float,
                    gen) -> list[float]:
    """Fit the PPO value head to the demonstrations' discounted returns-to-go; per-epoch MSE."""
    import torch

    policy = model.policy
    obs = policy.obs_to_tensor(demos.observations)[0]
    targets = torch.as_tensor(demos.returns_to_go(model.gamma), dtype=torch.float32, device=policy.device)
    params = list(policy.mlp_extractor.value_net.parameters()) + list(policy.value_net.parameters())
    optimiser = torch.optim.Adam(params, lr=learning_rate)
    history = []
    for _ in range(int(epochs)):
        perm = torch.randperm(obs_len(obs), generator=gen)
        total = 0.0
        for i in range(0, len(perm), batch_size):
            idx = perm[i:i + batch_size]
            batch_loss = _value_loss(model, obs_take(obs, idx), targets[idx])
            optimiser.zero_grad()
            batch_loss.backward()
            optimiser.step()
            total += float(batch_loss.detach()) * len(idx)
        history.append(total / obs_len(obs))
    return history


def clone_success(model, env_id: str, n_episodes: int, seed: int,
                  config: dict[str, Any] | None = None, frames: int = 1, workers: int | None = None) -> float:
    """Closed-loop success rate (``info["is_success"]`` at the end) of ``model`` driving alone,
    deterministically, on episodes ``reset(seed=seed + i)``; no expert labels, so these episodes do
    not count towards a demonstration budget. ``workers``: the episodes run as Ray tasks."""
    if workers is not None:
        from agents.distributed import check_workers, clone_successes

        return float(np.mean(clone_successes(model, env_id, int(n_episodes), int(seed), config, frames,
                                             check_workers(workers))))
    from agents.evaluation import run_episode
    from agents.policies import env_policy

    env = make_env(env_id, config, frames)
    policy = env_policy(model, env)  # a categorical clone drives through its command grid
    try:
        successes = [run_episode(env, policy, int(seed) + i)[0]["success"] for i in range(int(n_episodes))]
    finally:
        env.close()
    return float(np.mean(successes))
