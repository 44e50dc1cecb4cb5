"""DAgger, dataset aggregation (Ross et al. 2011), on a budget of expert-labelled episodes:
:func:`dagger` alternates recording (:func:`agents.demonstrations.collect_demonstrations`, with the
current clone driving) and behaviour cloning (:func:`agents.bc.behaviour_clone`) on the aggregate,
as its :class:`DAggerOptions` say; :func:`failure_weights` is its cost-sensitive sample weighting.
(The module is not called ``dagger``: ``agents.dagger`` is the function.)
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.bc import BCOptions, behaviour_clone, clone_success
from agents.demonstrations import Demonstrations, collect_demonstrations
from agents.options import is_int, resolve

#: which iterate :func:`dagger` returns
KEEP = ("last", "best")


@dataclass(frozen=True)
class DAggerOptions:
    """How :func:`dagger` spends its budget and picks its clone; every field is checked on
    construction (a ``ValueError`` naming it). :meth:`replace` gives a copy with some fields
    changed (those of :class:`~agents.bc.BCOptions` go to ``bc``).

    Attributes:
        rounds: a count of DAgger rounds (the clone-driven episodes split evenly over them) or a
            sequence of clone-driven episodes per round.
        initial_fraction: with a count of ``rounds``, the fraction of the budget driven by the
            expert first (at least one episode).
        keep: "last" returns the clone trained on all the data; "best" the best iterate (later
            wins ties), since a clone's closed-loop success varies a lot between iterates: with
            ``select_episodes > 0`` every iterate, the final one included, drives
            ``select_episodes`` episodes alone on seeds ``select_seed + i`` and the best success
            rate there wins (an honest selection that costs no expert labels; keep those seeds
            disjoint from the demonstrations' and from the ones you report on); otherwise the
            iterate whose own DAgger episodes reached the goal most often (no final clone is
            trained, since it would go unmeasured).
        select_episodes: clone-only selection episodes per iterate (``keep="best"``); 0: none.
        select_seed: the first selection episode's seed.
        action_noise: DART noise (action std) executed on top of the expert's labels in its own
            episodes (:func:`~agents.demonstrations.collect_demonstrations`).
        frames: the clone sees that many stacked observations (:mod:`bjadwa_env.wrappers`).
        failure_weight: > 0: in the clone-driven episodes, the last ``failure_horizon`` steps
            before a collision weigh ``1 + failure_weight`` (:func:`failure_weights`).
        failure_horizon: steps before a collision that ``failure_weight`` weighs.
        failure_drop: > 0: the last ``failure_drop`` steps before each such collision weigh 0
            instead — labels from states past the point of no return, where the expert's answer
            (brake hard on the road) is one it never gives in its own episodes and would be taught
            as the thing to do there.
        clone_seed: the seed of every cloning run (network initialisation, minibatches, held-out
            split; None: the episodes' ``seed``), to vary the training apart from the data.
        clone_candidates: ``k > 1`` (needs ``keep="best"`` with ``select_episodes``): every
            iterate trains ``k`` clones on the same data with cloning seeds ``clone_seed + j``
            (j < k) and keeps the one that drives best on the selection episodes — the cloning
            seed alone moves a clone's closed-loop success by several points, and choosing among
            seeds costs compute, not labels.
        bc: how every iterate is cloned (:class:`~agents.bc.BCOptions`).
    """

    # the budget (expert-driven episodes first, then the clone-driven rounds) and what is recorded
    rounds: int | tuple[int, ...] = 2
    initial_fraction: float = 0.5
    action_noise: float = 0.0
    frames: int = 1
    # which clone is returned, and how it is trained apart from the data
    keep: str = "last"
    select_episodes: int = 0
    select_seed: int = 1000
    clone_candidates: int = 1
    clone_seed: int | None = None
    # the weights of the clone-driven labels
    failure_weight: float = 0.0
    failure_horizon: int = 30
    failure_drop: int = 0
    # how each iterate is cloned
    bc: BCOptions = field(default_factory=BCOptions)

    def __post_init__(self) -> None:
        if self.keep not in KEEP:
            raise ValueError(f"keep must be 'last' or 'best', got {self.keep!r}")
        if not (np.isfinite(self.failure_weight) and self.failure_weight >= 0) or self.failure_horizon < 1:
            raise ValueError(f"failure_weight must be >= 0 and failure_horizon >= 1, got "
                             f"{self.failure_weight!r}, {self.failure_horizon!r}")
        if self.select_episodes < 0:
            raise ValueError(f"select_episodes must be >= 0, got {self.select_episodes}")
        if not is_int(self.clone_candidates) or self.clone_candidates < 1:
            raise ValueError(f"clone_candidates must be an integer >= 1, got {self.clone_candidates!r}")
        if self.clone_candidates > 1 and not self.select:
            raise ValueError("clone_candidates > 1 picks among clones on the selection episodes: it needs "
                             f"keep='best' and select_episodes > 0, got keep={self.keep!r}, "
                             f"select_episodes={self.select_episodes}")
        if not is_int(self.failure_drop) or self.failure_drop < 0:
            raise ValueError(f"failure_drop must be an integer >= 0, got {self.failure_drop!r}")
        if is_int(self.rounds):
            if self.rounds < 0:
                raise ValueError(f"rounds must be >= 0, got {self.rounds}")
        else:
            try:
                per_round = tuple(int(n) for n in self.rounds)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"rounds must be a count or a list of episodes per round, got "
                                 f"{self.rounds!r}") from exc
            if any(n < 1 for n in per_round):
                raise ValueError(f"rounds: every round needs at least one episode, got {list(self.rounds)}")
            object.__setattr__(self, "rounds", per_round)
        if not isinstance(self.bc, BCOptions):
            raise ValueError(f"bc must be a BCOptions, got {type(self.bc).__name__}")

    @property
    def select(self) -> bool:
        """Whether the iterates are chosen on selection episodes."""
        return self.keep == "best" and self.select_episodes > 0

    def budget(self, n_episodes: int) -> tuple[int, list[int]]:
        """``(expert-driven episodes, [clone-driven episodes per round])`` of a budget of
        ``n_episodes`` expert-labelled episodes (rounds with no episode dropped)."""
        if not is_int(n_episodes) or n_episodes < 1:
            raise ValueError(f"n_episodes must be a positive integer, got {n_episodes!r}")
        rounds = self.rounds
        if is_int(rounds):
            n_first = max(1, int(round(self.initial_fraction * n_episodes))) if rounds else int(n_episodes)
            rest = int(n_episodes) - n_first
            per_round = [rest // rounds + (1 if r < rest % rounds else 0) for r in range(rounds)]
        else:
            per_round = list(rounds)
            n_first = int(n_episodes) - sum(per_round)
            if n_first < 1:
                raise ValueError(f"rounds {per_round} leave no expert-driven episodes of the {n_episodes}")
        return n_first, [n for n in per_round if n > 0]

    def replace(self, **changes: Any) -> DAggerOptions:
        """A copy with ``changes``: fields of this class, or of :class:`~agents.bc.BCOptions`
        (applied to ``bc``); anything else is a ``ValueError`` naming it."""
        own = {f.name for f in dataclasses.fields(self)}
        bc_fields = {f.name for f in dataclasses.fields(BCOptions)}
        unknown = sorted(set(changes) - own - bc_fields)
        if unknown:
            raise ValueError(f"unknown DAgger option(s) {', '.join(map(repr, unknown))}; DAggerOptions has "
                             f"{', '.join(sorted(own))} and the BCOptions fields "
                             f"{', '.join(sorted(bc_fields))}")
        mine = {k: v for k, v in changes.items() if k in own}
        bc_changes = {k: v for k, v in changes.items() if k not in own}
        if bc_changes:
            mine["bc"] = mine.get("bc", self.bc).replace(**bc_changes)
        return dataclasses.replace(self, **mine) if mine else self


def failure_weights(demos: Demonstrations, weight: float, horizon: int) -> np.ndarray:
    """``[N]`` sample weights: ``1 + weight`` on the last ``horizon`` steps of every episode that
    ended in a collision, 1 elsewhere — in clone-driven (DAgger) episodes these are the states the
    clone crashed from, where the expert's label (brake, wait) matters most: a cost-sensitive
    weighting in the spirit of AggreVaTe (Ross & Bagnell 2014), with the collision as the cost."""
    w = np.ones(demos.n_steps)
    if demos.collisions is None or weight == 0:
        return w
    for start, length, crashed in zip(demos.episode_starts, demos.lengths, demos.collisions, strict=True):
        if crashed:
            w[start + max(0, length - int(horizon)):start + length] += float(weight)
    return w


def dagger(env_id: str, n_episodes: int, options: DAggerOptions | None = None, *, seed: int = 0,
           config: dict[str, Any] | None = None, expert=None, initial: Demonstrations | None = None,
           verbose: int = 0, progress: bool = True, workers: int | None = None, **changes: Any):
    """Behaviour cloning with DAgger (Ross et al. 2011) as ``options`` say: a budget of
    ``n_episodes`` expert-labelled episodes, the first ones (``options.initial_fraction``, or what
    a list of ``rounds`` leaves) driven by the expert (with DART noise ``action_noise``, if any),
    the rest split over the rounds and driven by the current clone (every visited state labelled
    by the expert); the clone is retrained on the aggregate after each round.

    Args:
        env_id, config: the env the episodes run on (``gym.make(env_id, config=config)``).
        n_episodes: the budget of expert-labelled episodes.
        options: :class:`DAggerOptions` (default: ``DAggerOptions()``).
        seed: episode ``i`` of the budget is ``reset(seed=seed + i)``; also the cloning seed unless
            ``options.clone_seed`` is set.
        expert: the labelling policy (a ``predict`` object or a factory ``env -> policy``; default
            :class:`agents.expert.ExpertPolicy`).
        initial: the expert-driven episodes already recorded (by
            :func:`~agents.demonstrations.collect_demonstrations` with the same ``env_id``,
            ``config``, ``seed``, ``action_noise`` and ``frames``, e.g. loaded from a saved file),
            used instead of recording them again; it must hold the expert-driven count.
        verbose: print each round's and iterate's success rate.
        progress: report the rounds and the episodes recorded on stderr.
        workers: ``K``: every episode (expert-driven, clone-driven, selection) runs as a Ray task, at
            most K at once (:mod:`agents.distributed`), with the serial run's results; the cloning
            stays here.
        changes: fields of :class:`DAggerOptions` or of :class:`~agents.bc.BCOptions` to change
            (``dagger(env_id, 10, rounds=1, epochs=5)``).

    Returns ``(model, demonstrations)``; ``model.bc_history["rounds"]`` lists the episodes, steps,
    the driving clone's success rate on its own episodes and (with selection) each iterate's
    ``select_success`` per round; ``"selected"`` is the iterate returned.
    """
    opts = resolve(options, DAggerOptions, changes)
    n_first, per_round = opts.budget(n_episodes)
    keep, select, frames = opts.keep, opts.select, opts.frames
    if initial is not None:
        if initial.n_episodes != n_first or initial.frames != frames or int(initial.seeds[0]) != seed:
            raise ValueError(f"initial demonstrations: {initial.n_episodes} episodes from seed "
                             f"{int(initial.seeds[0])} with {initial.frames} frames, but this DAgger run "
                             f"needs {n_first} expert-driven episodes from seed {seed} with {frames} frames")
        parts = [initial]
    else:
        parts = [collect_demonstrations(env_id, n_first, seed=seed, config=config, policy=expert,
                                        action_noise=opts.action_noise, frames=frames, progress=progress,
                                        workers=workers)]
    log = [{"round": 0, "episodes": n_first, "steps": parts[0].n_steps,
            "driver_success": parts[0].success_rate}]
    next_seed = seed + n_first
    measured: list[tuple[float, int, Any]] = []  # (closed-loop success, iterate, model)
    model = None
    for r in range(len(per_round) + 1):
        if r == len(per_round) and keep == "best" and not select and measured:
            break  # the final aggregate clone would go unmeasured
        data = Demonstrations.concatenate(parts)
        base_seed = seed if opts.clone_seed is None else opts.clone_seed
        candidates = []  # (selection success, -j, clone): the best, the lowest seed on ties
        for j in range(int(opts.clone_candidates)):
            model = behaviour_clone(data, opts.bc, seed=base_seed + j)
            if select:
                success = clone_success(model, env_id, opts.select_episodes, opts.select_seed, config, frames,
                                        workers)
                candidates.append((success, -j, model))
        if select:
            score, neg_j, model = max(candidates, key=lambda c: c[:2])
            log[r]["select_success"] = score
            if opts.clone_candidates > 1:
                log[r]["candidate_success"] = [c[0] for c in candidates]
                log[r]["clone_seed"] = base_seed - neg_j
            measured.append((score, r, model))
            if verbose:
                print(f"DAgger iterate {r}: {score:.0%} success on the {opts.select_episodes} selection "
                      "episodes", flush=True)
        if r == len(per_round):
            break
        n = per_round[r]
        if progress:
            print(f"DAgger round {r + 1} of {len(per_round)}", file=sys.stderr, flush=True)
        part = collect_demonstrations(env_id, n, seed=next_seed, config=config, policy=expert, driver=model,
                                      frames=frames, progress=progress, workers=workers)
        if opts.failure_weight:
            part.weights = failure_weights(part, opts.failure_weight, opts.failure_horizon)
        if opts.failure_drop:
            part.weights = (np.ones(part.n_steps) if part.weights is None else part.weights) \
                * (failure_weights(part, -1.0, opts.failure_drop) > 0)
        next_seed += n
        parts.append(part)
        if not select:
            measured.append((part.success_rate, r, model))
        log.append({"round": r + 1, "episodes": n, "steps": part.n_steps,
                    "driver_success": part.success_rate})
        if verbose:
            print(f"DAgger round {r + 1}: clone succeeded in {part.success_rate:.0%} of {n} episodes",
                  flush=True)
    demos = Demonstrations.concatenate(parts)
    selected = len(per_round)
    if keep == "best" and measured:
        _, selected, model = max(measured, key=lambda m: (m[0], m[1]))
    model.bc_history["rounds"] = log
    model.bc_history["selected"] = selected
    model.bc_history["selection"] = ({"episodes": int(opts.select_episodes), "seed": int(opts.select_seed)}
                                     if select else "driver_success" if keep == "best" else None)
    return model, demos
