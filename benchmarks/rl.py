"""Benchmark: the learned-vs-planner matrix — every policy on every scenario of the report protocol.

Policies P: ``expert`` (BJA* + improved DWA), ``classic`` (A* + classic DWA), ``bc`` (DAgger from at
most 200 expert-labelled episodes), ``ppo_bc`` (PPO from the clone, stopped once it matches the
expert), ``ppo_scratch`` and ``sac``. Scenarios S: those of the ``bjadwa-v0`` protocol
(:mod:`agents.protocol`): Oncoming, Crossing, Mixed and GridMap (learned GridMap policies train on the
generated ``"train"`` maps and are reported on the held-out ``"test"`` maps).

Goals measured here: BC ≥ 0.9× the expert's success; a learned policy at the expert's success with a
shorter mean time to goal within 2 M env steps; on GridMap a learned policy's test-map success ≥ 0.9×
the expert's.

Stages (each merges its results into ``rl.json`` — in ``benchmarks/scratch/``, or in the committed
``benchmarks/results/`` with ``--record`` — so they can run apart; the per-episode rows of the
comparison go to the CSV sidecar ``episodes/rl_compare_<scenario>.csv`` beside it, not committed;
models, demonstrations and logs go to ``--work``, default ``runs/bench_rl``)::

    python benchmarks/rl.py --stage bc --record              # DAgger + clone + expert/BC evaluation
    python benchmarks/rl.py --stage scratch --record         # PPO from scratch per scenario
    python benchmarks/rl.py --stage finetune --record        # PPO from each scenario's clone
    python benchmarks/rl.py --stage sac --record             # SAC from scratch per scenario
    python benchmarks/rl.py --stage compare --record         # ["compare"][S]["table"][P], report seeds
    python benchmarks/rl.py --stage generalization --record  # ["generalization"]["GridMap"]["table"]
    python benchmarks/rl.py --stage budget --record          # per-stage costs -> rl_budget.json
    python benchmarks/rl.py --stage all --record             # all six stages above, in order
    python benchmarks/rl.py --quick                          # every stage at a tiny budget (smoke run)

``--scenarios Oncoming Crossing`` (short names or ids) restricts a stage. The evaluation episodes
use the protocol's seeds ``EVAL_SEED + i`` (50000+i); demonstrations (expert-driven and DAgger) use
seeds ``0 .. 199``, DAgger's best-iterate selection (clone only) ``SELECT_SEED + i``, PPO's and
SAC's training envs ``PPO_SEED + i`` — disjoint, so no reported episode was seen in training or used
to pick a model.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents.protocol import get_protocol  # noqa: E402
from agents.provenance import provenance  # noqa: E402
from benchmarks._common import RESULTS, add_record_argument, episodes_path, output_path, write_json  # noqa: E402

PROTOCOL = get_protocol("bjadwa-v0")
SCENARIOS = tuple(env_id for env_id, _ in PROTOCOL.scenarios.values())
#: the scenario of the "ppo" section's runs (recorded as before; every scenario's runs are in "training")
FINETUNE_ENV = "bjadwa/Oncoming-v0"
#: reported episodes: the protocol's seeds EVAL_SEED + i, used for no decision (the cloning recipes
#: were compared on seeds 10000 + i during development)
EVAL_SEED = PROTOCOL.seed
DEMO_SEED = 0
PPO_SEED = 20_000
#: "ppo_bc" stops once it matches the expert (:func:`reached_expert`); the expert's side of that test
#: is measured on this many development episodes of the training config, seeded like the curve's
#: evaluation env (``PPO_SEED + 10_000`` on), never on the report seeds, and a curve evaluation that
#: matches it is confirmed on the same episodes
STOP_EPISODES = 100
#: the task config learned policies train on, where it differs from the protocol's (evaluation) one
TRAIN_TASK = {"GridMap": {"maps": "train"}}
#: reward weights (config ``reward``) the learned policies of a scenario train with, where they
#: differ from the env's defaults (``--train-reward`` overrides them); every evaluation reports the
#: protocol's config, so this shapes training only
TRAIN_REWARD: dict[str, dict[str, float]] = {}
#: SAC's budget per scenario (env steps): SAC makes a gradient step per env step, so it runs at a
#: small fraction of PPO's steps per second; this keeps --stage all within its 4 h (see --stage budget)
SAC_STEPS = 200_000
#: the policies of the matrix, in table order, and where their models are under --work/<scenario>/
LEARNED = {"bc": "bc_model.zip", "ppo_bc": "ppo_bc/final_model.zip",
           "ppo_bc_full": "ppo_bc_full/final_model.zip", "ppo_scratch": "ppo_scratch/final_model.zip",
           "sac": "sac/final_model.zip"}

#: env configs by observation type (the same for every stage and policy)
OBSERVATIONS = {"flat": None, "dict": {"observation": {"type": "dict"}},
                "conflict": {"observation": {"type": "conflict"}}}
#: the cloned network (larger than PPO's default: closed-loop success grew with it)
BC_HYPERPARAMS = {"policy_kwargs": {"net_arch": {"pi": [256, 256], "vf": [256, 256]}}}
#: DAgger's best iterate is chosen on clone-only episodes with these seeds (no expert labels, so
#: outside the 200-episode budget; disjoint from the demonstrations' 0..199 and from EVAL_SEED+i)
SELECT_SEED = 1000
#: per-scenario cloning recipe (``--obs``/``--frames``/``--first``/``--rounds`` override it): the
#: observation, stacked frames, expert-driven episodes, DAgger rounds (clone-driven episodes per
#: round) — 200 expert-labelled episodes in all — and the DART noise (action std) executed on top
#: of the expert's labels in its own episodes; ``"options"``: further fields of
#: :class:`agents.aggregation.DAggerOptions` (e.g. ``clone_candidates``, ``failure_drop``, ``clone_seed``)
#: or of its :class:`agents.bc.BCOptions` (e.g. ``action_grid``, ``bound_labels``, ``patience``),
#: which every iterate is cloned with; ``"teacher"`` (optional): overrides of the labelling
#: expert's ``"dwa"`` (:class:`planners.dwa.ImprovedDWAConfig`) and ``"fusion"`` keys over its
#: scenario preset (:func:`teacher_factory`; the matrix's ``expert`` row is the default expert)
BC_RECIPES = {
    "Oncoming": {"obs": "flat", "frames": 1, "first": 100, "rounds": [25] * 4, "dart": 0.0, "options": {}},
    # "conflict": the dict observation plus each mover's time to conflict with the ego's heading
    # line (the dict clone drove into crossing cars it had in view: a gap-acceptance error).
    # It was chosen over "dict" on the development seeds 10000+i (docs/rl.md). The cloning seed
    # alone moves a clone's success by several points, so each iterate keeps the best of 3 cloning
    # seeds on the selection episodes.
    "Crossing": {"obs": "conflict", "frames": 1, "first": 100, "rounds": [25] * 4, "dart": 0.3,
                 "options": {"clone_candidates": 3}},
    # Mixed: DART noise on the expert-driven episodes (compared on the development seeds 10000+i:
    # without it no clone passes Map 4's first bend; docs/rl.md). GridMap: Oncoming's recipe (DART
    # did not help there), cloned on the "train" maps.
    "Mixed": {"obs": "flat", "frames": 1, "first": 100, "rounds": [25] * 4, "dart": 0.3, "options": {}},
    "GridMap": {"obs": "flat", "frames": 1, "first": 100, "rounds": [25] * 4, "dart": 0.0, "options": {}},
}
#: PPO fine-tuning settings: a smaller step size and clip range than from scratch, a
#: frozen-actor warm-up for the critic, and the BC log-std (σ ≈ 0.2), so that the first updates
#: refine the cloned behaviour instead of overwriting it.
FINETUNE_HYPERPARAMS = {"learning_rate": 1e-4, "clip_range": 0.1, "n_steps": 2048, "batch_size": 256,
                        "n_epochs": 5, "ent_coef": 0.0, "target_kl": 0.02}


def short(env_id: str) -> str:
    return env_id.split("/")[-1].split("-")[0]


def env_id_of(name: str) -> str:
    """The env id of a protocol scenario given by short name or id."""
    for short_name, (env_id, _) in PROTOCOL.scenarios.items():
        if name in (short_name, env_id):
            return env_id
    raise SystemExit(f"unknown scenario {name!r}; the protocol's are {list(PROTOCOL.scenarios)}")


def merge(*configs: dict | None) -> dict | None:
    """The configs merged left to right (None when empty)."""
    out: dict = {}
    for c in configs:
        out.update(c or {})
    return out or None


def eval_config(name: str, config: dict | None) -> dict | None:
    """The protocol's config of scenario ``name`` with the observation keys of ``config``."""
    obs = {k: v for k, v in (config or {}).items() if k == "observation"}
    return merge(PROTOCOL.scenarios[name][1], obs)


def train_config(name: str, config: dict | None, reward: dict | None = None) -> dict | None:
    """The config learned policies of ``name`` train on: :data:`TRAIN_TASK`'s, else the protocol's,
    with the observation keys of ``config`` and the training reward weights (:data:`TRAIN_REWARD`'s,
    updated by ``reward``)."""
    obs = {k: v for k, v in (config or {}).items() if k == "observation"}
    weights = {**TRAIN_REWARD.get(name, {}), **(reward or {})}
    task = TRAIN_TASK.get(name, PROTOCOL.scenarios[name][1])
    return merge(task, obs, {"reward": weights} if weights else None)


def record_nested(path: Path, keys: tuple[str, ...], value) -> dict:
    """Set ``results[k0][k1]...[kn] = value`` in the JSON file (re-read first, like :func:`record`)."""
    results = load_results(path)
    node = results
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value
    return record(path, keys[0], None, None, results=results)


def load_results(path: Path) -> dict:
    return json.loads(path.read_text()) if path.is_file() else {}


def record(path: Path, section: str, name: str | None, value, results: dict | None = None) -> dict:
    """Set ``results[section][name] = value`` in the JSON file (re-read first, so stages running
    in separate processes do not overwrite each other's entries); return the whole results.
    ``results`` given: write those (already updated) instead."""
    if results is None:
        results = load_results(path)
        results.setdefault(section, {})[name] = value
    results["machine"] = {"cpus": os.cpu_count(), "python": platform.python_version(),
                          "platform": platform.platform()}
    results["provenance"] = provenance()      # of the latest write; per stage run in "stages"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(results, indent=2, default=float) + "\n")
    tmp.replace(path)
    return results


def evaluate_specs(specs: dict, env_id: str, n_episodes: int, config: dict | None, seed: int):
    """Evaluate policies on the same seeded episodes (``seed + i``; the report seeds unless
    ``--eval-seed`` says otherwise) with :func:`agents.evaluation.compare`.

    Returns (name -> aggregate metrics: success rate, at-fault collisions, time to goal, ...; the
    ``Comparison`` itself for its table, CSV and plots).
    """
    from agents.evaluation import compare

    comparison = compare(specs, env_id, n_episodes=n_episodes, seed=seed, config=config)
    return {name: report.aggregates() for name, report in comparison.reports.items()}, comparison


def bc_recipe(args, name: str) -> dict:
    """The scenario's :data:`BC_RECIPES` entry with the command line's overrides applied."""
    recipe = dict(BC_RECIPES.get(name, BC_RECIPES["Oncoming"]))
    for key in ("obs", "frames", "first", "rounds", "dart", "teacher"):
        if getattr(args, key) is not None:
            recipe[key] = getattr(args, key)
    if args.quick:
        recipe.update(first=1, rounds=[1], options={k: v for k, v in recipe["options"].items()
                                                         if k != "clone_candidates"})
    recipe["config"] = OBSERVATIONS[recipe["obs"]]
    recipe["train_config"] = train_config(name, recipe["config"])
    recipe["eval_config"] = eval_config(name, recipe["config"])
    return recipe


def teacher_factory(overrides: dict | None):
    """The policy that labels a scenario's demonstrations: the expert (``None``, DAgger's default),
    or, with a recipe's ``"teacher"`` overrides, the expert with those ``"dwa"`` / ``"fusion"``
    keys changed over its scenario preset (a factory ``env -> policy``, picklable for Ray)."""
    if not overrides:
        return None
    unknown = set(overrides) - {"dwa", "fusion"}
    if unknown:
        raise ValueError(f"teacher overrides take 'dwa' and 'fusion' keys, got {sorted(unknown)}")
    from agents.expert import ExpertPolicy

    return functools.partial(ExpertPolicy, **overrides)


def stage_bc(args) -> None:
    from agents.aggregation import DAggerOptions, dagger
    from agents.bc import BCOptions

    results = {}
    for env_id in args.scenarios:
        name = short(env_id)
        recipe = bc_recipe(args, name)
        config, frames, rounds = recipe["train_config"], recipe["frames"], recipe["rounds"]
        n_labelled = recipe["first"] + sum(rounds)
        work = args.work / name
        work.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        options = DAggerOptions(rounds=rounds, keep=args.keep, select_episodes=args.select_episodes,
                                select_seed=SELECT_SEED, action_noise=recipe["dart"], frames=frames,
                                bc=BCOptions(epochs=args.bc_epochs, hyperparams=BC_HYPERPARAMS))
        model, demos = dagger(env_id, n_labelled, options.replace(**recipe["options"]), seed=DEMO_SEED,
                              config=config, expert=teacher_factory(recipe.get("teacher")), verbose=1)
        bc_s = time.perf_counter() - t0
        demos.save(work / "demos.npz")
        model.save(work / "bc_model.zip")
        print(f"[{name}] {demos.n_episodes} expert-labelled episodes ({demos.n_steps} steps, "
              f"{len(rounds)} DAgger rounds) and cloning in {bc_s:.0f} s", flush=True)
        hist = model.bc_history
        t0 = time.perf_counter()
        specs = {"expert": "expert", "bc": str(work / "bc_model.zip")}
        table, comparison = evaluate_specs(specs, env_id, args.eval_episodes, recipe["eval_config"],
                                           args.eval_seed)
        eval_s = time.perf_counter() - t0
        expert, bc = table["expert"], table["bc"]
        ratio = bc["success_rate"] / expert["success_rate"] if expert["success_rate"] > 0 else float("nan")
        results = record(args.out, "bc", name, {
            "env_id": env_id, "config": recipe["config"], "train_config": config,
            "eval_config": recipe["eval_config"], "frames": frames, "dart_noise": recipe["dart"],
            "recipe_options": recipe["options"], "teacher": recipe.get("teacher"),
            "demo_episodes": demos.n_episodes,
            "demo_steps": demos.n_steps, "dagger_rounds": hist.get("rounds"), "dagger_keep": args.keep,
            "dagger_selected_iterate": hist.get("selected"), "dagger_selection": hist.get("selection"),
            "bc_epochs": args.bc_epochs, "bc_hyperparams": BC_HYPERPARAMS,
            "bc_train_loss": hist["train_loss"], "bc_val_loss": hist["val_loss"],
            "bc_val_action_mse": hist["val_action_mse"], "bc_best_epoch": hist["best_epoch"],
            "eval_episodes": args.eval_episodes, "eval_seed": args.eval_seed, "expert": expert, "bc": bc,
            "bc_over_expert_success": ratio, "goal_met": bool(ratio >= 0.9),
            "wall_s": {"collect_and_clone": bc_s, "evaluate": eval_s},
        })
        print(f"[{name}] expert success {expert['success_rate']:.3f}, BC {bc['success_rate']:.3f} "
              f"(ratio {ratio:.2f}); BC {bc_s:.0f} s", flush=True)
    if results:
        plot_bc_losses(results["bc"], args.out.with_name(args.out.stem + "_bc_loss.png"))


def reached_expert(target: dict, dt: float, env_id: str, config: dict | None):
    """A ``callback_after_eval`` that stops training once the policy matches the expert: its
    learning-curve evaluation reaches the expert's success rate (``target``, :func:`stop_target`) with
    a shorter mean time to goal over the successful episodes, and then so does the policy on the
    expert's own ``target`` episodes (the same seeds; a 20-episode curve evaluation alone passes by
    chance). Each such confirmation is kept in ``confirmations``."""
    from stable_baselines3.common.callbacks import BaseCallback

    from agents.evaluation import evaluate
    from agents.training import policy_for_env

    def matches(success_rate: float, time_to_goal: float) -> bool:
        return success_rate >= target["success_rate"] and time_to_goal < target["time_to_goal"]

    class ReachedExpert(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.confirmations: list[dict] = []

        def _policy(self, env):   # the model as load_policy would give it for this env
            return policy_for_env(self.model, env)

        def _on_step(self) -> bool:
            ev = self.parent
            successes = np.asarray(ev.evaluations_successes[-1], dtype=bool)
            lengths = np.asarray(ev.evaluations_length[-1], dtype=float)
            if not successes.any() or not matches(successes.mean(), lengths[successes].mean() * dt):
                return True
            agg = evaluate(self._policy, env_id, n_episodes=target["episodes"], seed=target["seed"],
                           config=config, keep_traces=0, progress=False).aggregates()
            confirmed = matches(agg["success_rate"], agg["time_to_goal"])
            self.confirmations.append({"timesteps": int(self.num_timesteps), "confirmed": confirmed,
                                       "success_rate": agg["success_rate"],
                                       "time_to_goal": agg["time_to_goal"]})
            return not confirmed

    return ReachedExpert()


def run_training(args, env_id: str, run: str, algo: str, steps: int, init, vf_warmup: int, hyperparams,
                 config, stop=None, extra: dict | None = None) -> None:
    """Train ``algo`` on ``env_id`` (``config``) into ``--work/<scenario>/<run>`` and record wall time,
    throughput and the learning curve in ``["training"][scenario][run]`` (and, for
    :data:`FINETUNE_ENV`'s PPO runs, in the ``"ppo"`` section as before)."""
    from agents.training import read_learning_curve, train

    name = short(env_id)
    log_dir = args.work / name / run
    t0 = time.perf_counter()
    model = train(algo, env_id, steps, n_envs=args.n_envs, seed=PPO_SEED, log_dir=log_dir,
                  config=config, init=init, vf_warmup_steps=vf_warmup, hyperparams=hyperparams,
                  eval_freq=args.eval_freq,
                  n_eval_episodes=args.curve_episodes, checkpoint_freq=100_000, callback_after_eval=stop,
                  vec_env=args.vec_env, progress_bar=False, verbose=0)
    wall = time.perf_counter() - t0
    try:
        curve = read_learning_curve(log_dir)
    except ValueError:   # no evaluation within the budget (eval_freq > steps)
        curve = {"timesteps": np.zeros(0), "success_rate": np.zeros(0), "mean_length": np.zeros(0)}
    entry = {
        "env_id": env_id, "algo": algo, "budget_timesteps": steps, "timesteps": int(model.num_timesteps),
        "stopped_early": bool(model.num_timesteps < steps), "n_envs": args.n_envs,
        "vec_env": args.vec_env, "wall_s": wall, "steps_per_s": model.num_timesteps / wall,
        "hyperparams": hyperparams, "vf_warmup_steps": vf_warmup, "config": config,
        "curve": {k: v.tolist() for k, v in curve.items()}, **(extra or {}),
    }
    results = record_nested(args.out, ("training", name, run), entry)
    if env_id == FINETUNE_ENV and algo == "ppo":
        results = record(args.out, "ppo", run, entry)
    last = curve["success_rate"][-1] if len(curve["success_rate"]) else float("nan")
    print(f"[{name} {run}] {model.num_timesteps} steps in {wall:.0f} s; last eval success {last:.2f}",
          flush=True)
    plot_curves(args, results, name)


def stage_scratch(args) -> None:
    for env_id in args.scenarios:
        name = short(env_id)
        config = train_config(name, scenario_config(args, name), args.train_reward)
        run_training(args, env_id, "ppo_scratch", "ppo", args.ppo_steps, init=None, vf_warmup=0,
                     hyperparams=None, config=config)


def stage_sac(args) -> None:
    for env_id in args.scenarios:
        name = short(env_id)
        run_training(args, env_id, "sac", "sac", args.sac_steps, init=None, vf_warmup=0, hyperparams=None,
                     config=train_config(name, scenario_config(args, name), args.train_reward))


def stage_finetune(args) -> None:
    from agents.training import load_policy, make_env

    for env_id in args.scenarios:
        name = short(env_id)
        bc_path = args.work / name / "bc_model.zip"
        if not bc_path.is_file():
            raise SystemExit(f"{bc_path} missing: run --stage bc first")
        config = train_config(name, scenario_config(args, name), args.train_reward)
        env = make_env(env_id, config)
        dt = float(env.unwrapped.dt) if hasattr(env.unwrapped, "dt") else 0.1
        bc = load_policy(bc_path)   # the bare model (a stacked clone is trained on a stacked env)
        env.close()
        stop, extra = None, {"stop_target": None}
        if args.stop_at_expert:
            target = stop_target(env_id, config, 2 if args.quick else STOP_EPISODES)
            stop = reached_expert(target, dt, env_id, config)
            # the confirmations list fills while training, before run_training writes its entry
            extra = {"stop_target": target, "stop_confirmations": stop.confirmations}
        # stopping at the expert gives "ppo_bc"; the whole budget (--no-stop) gives "ppo_bc_full"
        hyperparams = {**FINETUNE_HYPERPARAMS, **({"n_steps": 512} if args.quick else {})}
        run_training(args, env_id, "ppo_bc" if args.stop_at_expert else "ppo_bc_full", "ppo", args.ppo_steps,
                     init=bc, vf_warmup=args.vf_warmup, hyperparams=hyperparams, config=config, stop=stop,
                     extra=extra)


def stop_target(env_id: str, config: dict | None, n_episodes: int) -> dict:
    """The expert's success rate and mean time to goal on the development episodes that ``ppo_bc``'s
    stopping test compares against (:data:`STOP_EPISODES`; seeds ``PPO_SEED + 10_000 + i``)."""
    from agents.evaluation import evaluate

    seed = PPO_SEED + 10_000
    report = evaluate("expert", env_id, n_episodes=n_episodes, seed=seed, config=config, keep_traces=0)
    agg = report.aggregates()
    return {"success_rate": agg["success_rate"], "time_to_goal": agg["time_to_goal"], "episodes": n_episodes,
            "seed": seed}


def stage_throughput(args) -> None:
    """PPO training throughput (env steps per second, learning included) per VecEnv type and
    torch thread count, on Oncoming with ``--n-envs`` envs, no evaluation or checkpoints."""
    import tempfile

    from agents.training import train

    steps = 4096 if args.quick else 32_768
    for vec_env, threads in (("subproc", 1), ("dummy", 1), ("subproc", None), ("dummy", None)):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            train("ppo", FINETUNE_ENV, steps, n_envs=args.n_envs, seed=0, log_dir=tmp, config=args.config,
                  eval_freq=0, checkpoint_freq=0, vec_env=vec_env, torch_threads=threads, progress_bar=False,
                  verbose=0)
            wall = time.perf_counter() - t0
        label = f"{vec_env}, torch threads {'default' if threads is None else threads}"
        record(args.out, "throughput", label, {"vec_env": vec_env, "torch_threads": threads,
                                              "steps": steps, "n_envs": args.n_envs, "wall_s": wall,
                                              "steps_per_s": steps / wall})
        print(f"[throughput] {label}: {steps / wall:.0f} steps/s", flush=True)


def scenario_config(args, name: str):
    """The observation config the scenario's clone was trained with (recorded by the bc stage), else
    the recipe's (or ``--obs``'s): every policy of a scenario drives with the same observation."""
    bc = load_results(args.out).get("bc", {}).get(name)
    if bc and "config" in bc:
        return bc["config"]
    if args.obs is not None:
        return args.config
    return OBSERVATIONS[BC_RECIPES.get(name, BC_RECIPES["Oncoming"])["obs"]]


def matrix_specs(args, name: str) -> dict:
    """Policy name -> spec of every policy of the matrix that exists for scenario ``name``."""
    specs = {"expert": "expert", "classic": "classic"}
    for label, rel in LEARNED.items():
        path = args.work / name / rel
        if path.is_file():
            specs[label] = str(path)
    return specs


def stage_compare(args) -> None:
    for env_id in args.scenarios:
        name = short(env_id)
        specs = matrix_specs(args, name)
        t0 = time.perf_counter()
        config = eval_config(name, scenario_config(args, name))
        table, comparison = evaluate_specs(specs, env_id, args.eval_episodes, config, args.eval_seed)
        comparison.to_csv(episodes_path(args.out.with_name(f"{args.out.stem}_compare_{name}.json")))
        comparison.plot(args.out.parent / f"{args.out.stem}_compare")
        (args.out.with_name(f"{args.out.stem}_compare_{name}.txt")).write_text(comparison.table() + "\n")
        print(comparison.table(), flush=True)
        record(args.out, "compare", name, {"env_id": env_id, "config": config, "protocol": PROTOCOL.name,
                                           "train_config": train_config(name, scenario_config(args, name),
                                                                        args.train_reward),
                                           "eval_episodes": args.eval_episodes,
                                           "eval_seed": args.eval_seed, "table": table,
                                           "wall_s": time.perf_counter() - t0})


def stage_generalization(args) -> None:
    """GridMap: every policy on the training maps and on the held-out test maps (the same report
    seeds; the test column is the compare stage's table when that was measured on these episodes)."""
    name = "GridMap"
    env_id = env_id_of(name)
    obs = scenario_config(args, name)
    configs = {"train": train_config(name, obs), "test": eval_config(name, obs)}
    specs = matrix_specs(args, name)
    t0 = time.perf_counter()
    cmp = load_results(args.out).get("compare", {}).get(name, {})
    reuse = (cmp.get("config") == configs["test"] and cmp.get("eval_episodes") == args.eval_episodes
             and cmp.get("eval_seed") == args.eval_seed)
    tables = {}
    for split, config in configs.items():
        have = cmp.get("table", {}) if split == "test" and reuse else {}
        todo = {k: v for k, v in specs.items() if k not in have}
        measured = evaluate_specs(todo, env_id, args.eval_episodes, config, args.eval_seed)[0] if todo else {}
        tables[split] = {**have, **measured}
    table = {p: {"train": tables["train"][p], "test": tables["test"][p]} for p in specs}
    for p, row in table.items():
        print(f"[generalization] {p:>12}: success train {row['train']['success_rate']:.3f} "
              f"test {row['test']['success_rate']:.3f}", flush=True)
    record_nested(args.out, ("generalization", name), {
        "env_id": env_id, "train_config": configs["train"], "test_config": configs["test"],
        "eval_episodes": args.eval_episodes, "eval_seed": args.eval_seed, "table": table,
        "wall_s": time.perf_counter() - t0})


def plot_bc_losses(bc: dict, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    for i, (name, row) in enumerate(bc.items()):
        ax.plot(row["bc_train_loss"], color=f"C{i}", label=f"{name} train")
        ax.plot(row["bc_val_loss"], color=f"C{i}", linestyle="--", label=f"{name} held-out")
    ax.set(xlabel="epoch", ylabel="action MSE", yscale="log", title="Behaviour cloning loss")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_curves(args, results: dict, name: str) -> None:
    """The learning curves of scenario ``name``'s runs (``rl_learning_curves[_<name>].png``)."""
    import matplotlib.pyplot as plt

    from agents.training import plot_learning_curves

    runs = {run: args.work / name / run for run in results.get("training", {}).get(name, {})
            if (args.work / name / run / "eval" / "evaluations.npz").is_file()}
    if not runs:
        return
    refs = {}
    bc = results.get("bc", {}).get(name)
    if bc:
        refs = {"expert": bc["expert"]["success_rate"], "BC (start)": bc["bc"]["success_rate"]}
    suffix = "" if name == short(FINETUNE_ENV) else f"_{name}"
    png = args.out.with_name(args.out.stem + f"_learning_curves{suffix}.png")
    fig = plot_learning_curves(runs, png, references=refs,
                               title=f"{name}: evaluation every {args.eval_freq} steps")
    plt.close(fig)


def stage_budget(args) -> None:
    """Measure each stage's unit costs per scenario (expert, classic and learned-policy episodes, PPO
    and SAC steps per second) and estimate the wall time of ``--stage all`` at the full budgets from
    them (the bc stage of a scenario with a measured run in ``rl.json`` uses that run's wall time).
    Writes ``rl_budget.json`` beside ``--out``."""
    import tempfile

    import stable_baselines3  # noqa: F401  (imported before any timing: the first import takes seconds)

    from agents.evaluation import evaluate
    from agents.training import train

    n_eval = 1 if args.quick else 5
    steps = {"ppo": 2048 if args.quick else 8192, "sac": 1200 if args.quick else 3000}
    committed = load_results(RESULTS / "rl.json")
    full = {"eval_episodes": PROTOCOL.episodes, "ppo_steps": 1_000_000, "sac_steps": args.full_sac_steps,
            "demo_episodes": 200, "select_episodes": 200, "iterates": 5}
    out: dict = {"full_budget": full, "scenarios": {}}
    total = 0.0
    for env_id in args.scenarios:
        name = short(env_id)
        obs = scenario_config(args, name)
        unit: dict = {}
        for policy in ("expert", "classic"):   # untimed: numba's first-call compilation and the caches
            evaluate(policy, env_id, n_episodes=1, seed=29_999, config=eval_config(name, obs), keep_traces=0,
                     progress=False)
        for policy in ("expert", "classic"):
            t0 = time.perf_counter()
            rep = evaluate(policy, env_id, n_episodes=n_eval, seed=30_000, config=eval_config(name, obs),
                           keep_traces=0)
            unit[f"{policy}_episode_s"] = (time.perf_counter() - t0) / n_eval
            unit[f"{policy}_episode_steps"] = float(np.mean([r["steps"] for r in rep.rows]))
        with tempfile.TemporaryDirectory() as tmp:
            for algo in ("ppo", "sac"):
                t0 = time.perf_counter()
                model = train(algo, env_id, steps[algo], n_envs=args.n_envs, seed=0, log_dir=tmp,
                              config=train_config(name, obs), eval_freq=0, checkpoint_freq=0,
                              vec_env=args.vec_env, progress_bar=False, verbose=0)
                # SAC: only the steps after its learning_starts (1000, no gradient steps before) count,
                # a conservative rate for a run that is nearly all gradient steps
                counted = steps[algo] - (1000 if algo == "sac" else 0)
                unit[f"{algo}_steps_per_s"] = counted / (time.perf_counter() - t0)
            model.save(Path(tmp) / "m.zip")
            # a learned policy's cost per step (an untrained one: its episodes are short) times the
            # expert's episode length (a trained policy's episodes are about as long)
            t0 = time.perf_counter()
            rep = evaluate(str(Path(tmp) / "m.zip"), env_id, n_episodes=n_eval, seed=30_000,
                           config=eval_config(name, obs), keep_traces=0)
            unit["learned_step_s"] = (time.perf_counter() - t0) / sum(r["steps"] for r in rep.rows)
            unit["learned_episode_s"] = unit["learned_step_s"] * unit["expert_episode_steps"]
        recipe = BC_RECIPES.get(name, BC_RECIPES["Oncoming"])
        candidates = recipe["options"].get("clone_candidates", 1)
        measured_bc = committed.get("bc", {}).get(name, {}).get("wall_s", {}).get("collect_and_clone")
        if measured_bc:
            bc_s = float(measured_bc)
        else:   # the expert's labelled episodes, the clone-driven selection episodes, 80 epochs per iterate
            clone_train = 60.0
            bc_s = (full["demo_episodes"] * unit["expert_episode_s"]
                    + full["iterates"] * full["select_episodes"] * candidates * unit["learned_episode_s"]
                    + full["iterates"] * candidates * clone_train)
        eval_one = {"expert": unit["expert_episode_s"], "classic": unit["classic_episode_s"],
                    **{p: unit["learned_episode_s"] for p in ("bc", "ppo_bc", "ppo_scratch", "sac")}}
        n = full["eval_episodes"]
        stage = {
            "bc": bc_s + n * (eval_one["expert"] + eval_one["bc"]),
            "scratch": full["ppo_steps"] / unit["ppo_steps_per_s"],
            "finetune": full["ppo_steps"] / unit["ppo_steps_per_s"],
            "sac": full["sac_steps"] / unit["sac_steps_per_s"],
            "compare": n * sum(eval_one.values()),
            "generalization": n * sum(eval_one.values()) if name == "GridMap" else 0.0,
        }
        out["scenarios"][name] = {"unit_costs": unit, "bc_from_measured_run": bool(measured_bc),
                                  "stage_s": stage, "total_s": sum(stage.values())}
        total += sum(stage.values())
        print(f"[budget] {name}: " + ", ".join(f"{k} {v / 60:.1f} min" for k, v in stage.items()), flush=True)
    out["total_s"] = total
    out["total_h"] = total / 3600
    path = write_json(args.out.with_name(args.out.stem + "_budget.json"), out, indent=2)
    print(f"[budget] --stage all at the full budgets: {total / 3600:.2f} h (estimate) -> {path}", flush=True)


def _pct(v: float) -> str:
    if v is None or v != v:
        return "—"
    return f"{100 * v:.0f} %" if abs(100 * v - round(100 * v)) < 1e-9 else f"{100 * v:.1f} %"


def _num(v: float, fmt: str = ".1f") -> str:
    return "—" if v is None or v != v else format(v, fmt)


def stage_report(args) -> None:
    """Print markdown tables from the JSON results (the docs' RL results page renders the same file)."""
    results = load_results(args.out)
    lines = ["| scenario | obs | frames | expert-labelled episodes (expert-driven + DAgger rounds) | "
             "selected iterate | expert success | BC success | BC / expert | goal ≥ 0.9 | collect + clone |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, row in results.get("bc", {}).items():
        obs = (row.get("config") or {}).get("observation", {}).get("type", "flat")
        rounds = row.get("dagger_rounds") or []
        split = " + ".join(str(r["episodes"]) for r in rounds)
        lines.append(f"| {name} | {obs} | {row.get('frames', 1)} | {row['demo_episodes']} ({split}) | "
                     f"{row.get('dagger_selected_iterate')} | "
                     f"{_pct(row['expert']['success_rate'])} | {_pct(row['bc']['success_rate'])} | "
                     f"{_num(row['bc_over_expert_success'], '.2f')} | "
                     f"{'yes' if row['goal_met'] else 'no'} | "
                     f"{row['wall_s']['collect_and_clone']:.0f} s |")
    print("\n".join(lines) + "\n")
    for name, row in results.get("bc", {}).items():
        per = ", ".join(f"{_pct(r.get('select_success'))}" for r in row.get("dagger_rounds") or [])
        print(f"{name}: selection success per DAgger iterate: {per}")
    print()
    lines = ["| run | steps | wall | steps/s | last eval success | last eval mean length (steps) |",
             "|---|---|---|---|---|---|"]
    for run, row in results.get("ppo", {}).items():
        c = row["curve"]
        lines.append(f"| {run} | {row['timesteps']:,} | {row['wall_s']:.0f} s | {row['steps_per_s']:.0f} | "
                     f"{_pct(c['success_rate'][-1])} | {_num(c['mean_length'][-1], '.0f')} |")
    print("\n".join(lines) + "\n")
    for cmp in results.get("compare", {}).values():
        lines = [f"**{cmp['env_id']}** ({cmp['eval_episodes']} episodes, seeds {cmp['eval_seed']}+i)", "",
                 "| policy | success | at-fault | timeout | time to goal (s) | speed mean (m/s) | "
                 "yaw-rate std | jerk rms | min clearance (m) | ms/step |", "|---" * 10 + "|"]
        for policy, a in cmp["table"].items():
            lines.append(f"| {policy} | {_pct(a['success_rate'])} | {_pct(a['at_fault_rate'])} | "
                         f"{_pct(a['timeout_rate'])} | {_num(a['time_to_goal'])} | "
                         f"{_num(a['speed_mean'], '.2f')} | "
                         f"{_num(a['angular_velocity_std'], '.3f')} | {_num(a['jerk_rms'], '.2f')} | "
                         f"{_num(a['min_clearance'], '.2f')} | {_num(a['plan_ms'], '.2f')} |")
        print("\n".join(lines) + "\n")
    from agents.protocol import generalization_goal, matrix_goals

    for name, cmp in results.get("compare", {}).items():
        g = matrix_goals(cmp["table"])
        print(f"{name}: BC success score {_num(g['bc_success_score'])} (goal ≥ 90: "
              f"{'met' if g['bc_goal_met'] else 'not met'}); at the expert's success and faster: "
              f"{', '.join(g['at_expert']) or 'none'}")
    for name, gen in results.get("generalization", {}).items():
        g = generalization_goal(gen["table"])
        print(f"{name} test maps: best learned {g['best']}, success score {_num(g['test_success_score'])} "
              f"(goal ≥ 90: {'met' if g['goal_met'] else 'not met'})")
    print()
    for gen in results.get("generalization", {}).values():
        lines = [f"**{gen['env_id']} generalization** ({gen['eval_episodes']} episodes per split, seeds "
                 f"{gen['eval_seed']}+i)", "", "| policy | success (train maps) | success (test maps) | "
                 "time to goal train / test (s) |", "|---|---|---|---|"]
        for policy, row in gen["table"].items():
            tr, te = row["train"], row["test"]
            lines.append(f"| {policy} | {_pct(tr['success_rate'])} | {_pct(te['success_rate'])} | "
                         f"{_num(tr['time_to_goal'])} / {_num(te['time_to_goal'])} |")
        print("\n".join(lines) + "\n")
    for label, row in results.get("throughput", {}).items():
        print(f"| {label} | {row['steps_per_s']:.0f} |")


STAGES = ("bc", "scratch", "finetune", "sac", "compare", "generalization")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--stage", choices=(*STAGES, "throughput", "budget", "report", "all"), default="all")
    parser.add_argument("--quick", action="store_true",
                        help="tiny budgets (smoke run; writes to a scratch dir)")
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS),
                        help="protocol scenarios (short names or ids; default: all)")
    parser.add_argument("--first", type=int, default=None,
                        help="expert-driven episodes before the DAgger rounds (default: the recipe's)")
    parser.add_argument("--rounds", type=int, nargs="*", default=None,
                        help="clone-driven episodes per DAgger round (none: plain BC; default: the recipe's)")
    parser.add_argument("--keep", choices=("last", "best"), default="best",
                        help="DAgger: return the last clone or the best iterate on the selection episodes")
    parser.add_argument("--select-episodes", type=int, default=200,
                        help="clone-only episodes (seeds 1000+i) per DAgger iterate for --keep best")
    parser.add_argument("--obs", choices=tuple(OBSERVATIONS), default=None,
                        help="observation type (config observation.type; default: the recipe's)")
    parser.add_argument("--frames", type=int, default=None, help="stacked frames (default: the recipe's)")
    parser.add_argument("--dart", type=float, default=None,
                        help="DART noise on the expert-driven episodes (default: the recipe's)")
    parser.add_argument("--teacher", type=json.loads, default=None,
                        help="JSON overrides of the labelling expert (default: the recipe's), "
                             "e.g. '{\"dwa\": {\"safety_margin\": 0.2}}'")
    parser.add_argument("--bc-epochs", type=int, default=80)
    parser.add_argument("--eval-episodes", type=int, default=PROTOCOL.episodes)
    parser.add_argument("--eval-seed", type=int, default=EVAL_SEED,
                        help="first seed of the evaluation episodes (default: the protocol's report seeds; "
                             "tune on others, e.g. 10000, which --record refuses)")
    parser.add_argument("--ppo-steps", type=int, default=1_000_000)
    parser.add_argument("--sac-steps", type=int, default=SAC_STEPS)
    parser.add_argument("--train-reward", type=json.loads, default=None,
                        help="JSON reward weights for PPO/SAC training, e.g. '{\"collision\": -50}' "
                             "(over TRAIN_REWARD's; evaluation keeps the protocol's reward)")
    parser.add_argument("--n-envs", type=int, default=2)
    parser.add_argument("--vf-warmup", type=int, default=20_000)
    parser.add_argument("--eval-freq", type=int, default=25_000)
    parser.add_argument("--curve-episodes", type=int, default=20)
    parser.add_argument("--vec-env", choices=("subproc", "dummy"), default="dummy",
                        help="SB3 VecEnv for PPO (dummy is faster for this cheap env: --stage throughput)")
    parser.add_argument("--no-stop", dest="stop_at_expert", action="store_false",
                        help="fine-tune for the whole budget instead of stopping once the expert is matched")
    parser.add_argument("--work", type=Path, default=ROOT / "runs" / "bench_rl")
    parser.add_argument("--out", type=Path, default=None,
                        help="results JSON (default: rl.json in the output folder; rl_quick.json if --quick)")
    add_record_argument(parser)
    args = parser.parse_args(argv)
    if args.record and args.eval_seed != EVAL_SEED:
        parser.error(f"--record reports the protocol's seeds: drop --eval-seed {args.eval_seed} "
                     f"(development seeds are for tuning; the default is {EVAL_SEED})")
    args.out = output_path("rl_quick.json" if args.quick else "rl.json", args.record, args.quick, args.out)
    args.scenarios = [env_id_of(s) for s in args.scenarios]
    args.config = OBSERVATIONS[args.obs or "flat"]
    args.full_sac_steps = args.sac_steps
    if args.quick:
        args.bc_epochs, args.eval_episodes, args.select_episodes = 2, 2, 1
        args.ppo_steps, args.sac_steps, args.vf_warmup = 2048, 1100, 512
        args.eval_freq, args.curve_episodes = 1024, 1
        args.work = args.work.with_name(args.work.name + "_quick")
    command = " ".join(["python", "benchmarks/rl.py", *(sys.argv[1:] if argv is None else argv)])
    stages = STAGES if args.stage == "all" else (args.stage,)
    run = {"bc": stage_bc, "scratch": stage_scratch, "finetune": stage_finetune, "sac": stage_sac,
           "compare": stage_compare, "generalization": stage_generalization, "throughput": stage_throughput,
           "budget": stage_budget, "report": stage_report}
    for stage in stages:
        if stage == "generalization" and "bjadwa/GridMap-v0" not in args.scenarios:
            continue
        t0 = time.perf_counter()
        run[stage](args)
        if stage in ("report", "budget"):
            continue
        # per stage and scenario set: runs of disjoint scenarios can go side by side into one file
        record_nested(args.out, ("stages", stage, "+".join(short(s) for s in args.scenarios)),
                      {"wall_s": time.perf_counter() - t0, "command": command, "provenance": provenance()})
    return 0


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    sys.exit(main())
