"""``bjadwa train``: train a stable-baselines3 PPO/SAC agent, optionally warm-started by behaviour
cloning from the planner expert.

Examples::

    bjadwa train --algo ppo --env bjadwa/Oncoming-v0 --timesteps 200000 --log-dir runs/ppo
    bjadwa train --algo ppo --env bjadwa/Oncoming-v0 --timesteps 200000 --init bc --demos 100
    bjadwa train --algo ppo --env bjadwa/Oncoming-v0 --timesteps 100000 --init runs/ppo/final_model.zip
    bjadwa train --engine rllib --algo ppo --env bjadwa/Oncoming-v0 --timesteps 200000 \
        --num-env-runners 2 --log-dir runs/rllib-ppo        # RLlib (the distributed extra)

``--init PATH.zip`` loads (unpickles) that model file: only pass files you trust.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from agents.cli._common import (
    check_config,
    check_env_id,
    check_non_negative,
    check_output_dir,
    check_positive,
    json_arg,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--engine", default="sb3", choices=("sb3", "rllib"),
                        help="sb3 (stable-baselines3, default) | rllib (Ray RLlib, the distributed extra)")
    parser.add_argument("--algo", default="ppo", help="ppo | sac (default ppo; rllib: ppo)")
    parser.add_argument("--env", default="bjadwa/Oncoming-v0", help="env id (default bjadwa/Oncoming-v0)")
    parser.add_argument("--timesteps", type=int, default=200_000, help="total env steps (default 200000)")
    parser.add_argument("--n-envs", type=int, default=2,
                        help="parallel envs, SubprocVecEnv if > 1 (default 2)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--log-dir", default=None, help="output folder (default runs/<algo>-<env name>)")
    parser.add_argument("--config", default=None, help="env config: JSON object or path of a .json file")
    parser.add_argument("--hyperparams", default=None,
                        help="SB3 constructor overrides: JSON object or path of a .json file")
    parser.add_argument("--init", default=None,
                        help="'bc' (behaviour cloning from the expert first) or a model .zip you trust")
    parser.add_argument("--demos", type=int, default=100, help="expert episodes for --init bc (default 100)")
    parser.add_argument("--demos-file", default=None,
                        help="with --init bc: reuse these demonstrations (.npz) instead of collecting")
    parser.add_argument("--dagger-rounds", type=int, default=0,
                        help="with --init bc: DAgger rounds within the --demos budget (default 0: plain BC)")
    parser.add_argument("--bc-epochs", type=int, default=50, help="behaviour-cloning epochs (default 50)")
    parser.add_argument("--frames", type=int, default=None,
                        help="stack the last N observations (default: the --init model's, else 1)")
    parser.add_argument("--select-episodes", type=int, default=0,
                        help="with --dagger-rounds: return the DAgger iterate that drives best on this many "
                             "clone-only episodes (seeds 1000+i; default 0: the last iterate)")
    parser.add_argument("--vf-warmup", type=int, default=None,
                        help="PPO: steps with the actor frozen first (default 20000 with --init, else 0)")
    parser.add_argument("--eval-freq", type=int, default=10_000, help="evaluate every N steps (0: never)")
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--checkpoint-freq", type=int, default=50_000,
                        help="checkpoint every N steps (0: never)")
    parser.add_argument("--overwrite", action="store_true",
                        help="write into a --log-dir that already holds files (default: refuse)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.add_argument("--num-env-runners", type=int, default=2,
                        help="rllib: EnvRunner actors sampling in parallel (default 2; 0: in this process)")
    parser.add_argument("--address", default=None,
                        help="rllib / --workers: Ray cluster to join (default RAY_ADDRESS, else local Ray)")
    parser.add_argument("--workers", type=int, default=None,
                        help="with --init bc: collect the demonstrations as Ray tasks, K at once")


def _run_rllib(args: argparse.Namespace) -> int:
    from agents.distributed import import_ray

    import_ray(rllib=True)  # without the extra: the pip command, exit 2
    from agents.rllib import train_rllib

    check_positive(timesteps=args.timesteps)
    check_env_id(args.env)
    config = json_arg(args.config, "config")
    check_config(args.env, config)
    log_dir = check_output_dir(args.log_dir or f"runs/rllib-{args.algo}-{args.env.split('/')[-1]}",
                               "--log-dir", overwrite=args.overwrite)
    run = train_rllib(args.env, args.timesteps, num_env_runners=args.num_env_runners, seed=args.seed,
                      log_dir=log_dir, config=config, algo=args.algo, address=args.address,
                      hyperparams=json_arg(args.hyperparams, "hyperparams"),
                      verbose=int(not args.no_progress))
    print(f"RLlib {args.algo}: {run['env_steps']} env steps at {run['env_steps_per_s']:.0f} steps/s; "
          f"checkpoint {log_dir / run['checkpoint']}; evaluate with: bjadwa evaluate --policy {log_dir} "
          f"--env {args.env}")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.engine == "rllib":
        return _run_rllib(args)
    from agents.training import algorithm_class

    algorithm_class(args.algo)  # unknown algo: ValueError listing the choices (needs the rl extra)
    from agents.training import train

    check_positive(timesteps=args.timesteps, n_envs=args.n_envs, demos=args.demos, bc_epochs=args.bc_epochs,
                   frames=args.frames, eval_episodes=args.eval_episodes)
    check_non_negative(seed=args.seed, dagger_rounds=args.dagger_rounds, select_episodes=args.select_episodes,
                       vf_warmup=args.vf_warmup, eval_freq=args.eval_freq,
                       checkpoint_freq=args.checkpoint_freq)
    check_env_id(args.env)
    config = json_arg(args.config, "config")
    hyperparams = json_arg(args.hyperparams, "hyperparams")
    check_config(args.env, config)
    if args.init not in (None, "bc"):
        init_path = Path(args.init)
        if not (init_path.is_file() or init_path.with_suffix(".zip").is_file()):
            raise ValueError(f"--init: no such model file {args.init!r} (or pass 'bc')")
    if args.demos_file is not None and args.init != "bc":
        raise ValueError("--demos-file needs --init bc")
    demos = None
    if args.init == "bc" and not args.dagger_rounds and args.demos_file and Path(args.demos_file).is_file():
        from agents.demonstrations import Demonstrations

        demos = Demonstrations.load(args.demos_file)
        demos.check_provenance(args.env, config, args.frames)
    log_dir = check_output_dir(args.log_dir or f"runs/{args.algo}-{args.env.split('/')[-1]}", "--log-dir",
                               overwrite=args.overwrite)
    if args.workers is not None:
        from agents.distributed import check_workers, init_ray

        check_workers(args.workers)
        init_ray(args.address)
    init = args.init
    if init == "bc" and args.dagger_rounds:
        from agents.aggregation import DAggerOptions, dagger
        from agents.bc import BCOptions

        options = DAggerOptions(rounds=args.dagger_rounds, keep="best" if args.select_episodes else "last",
                                select_episodes=args.select_episodes, frames=args.frames or 1,
                                bc=BCOptions(algo=args.algo, epochs=args.bc_epochs, hyperparams=hyperparams))
        init, demos = dagger(args.env, args.demos, options, seed=args.seed + 100_000, config=config,
                             verbose=1, progress=not args.no_progress, workers=args.workers)
        saved = demos.save(args.demos_file or log_dir / "demos.npz")
        print(f"DAgger: {demos.n_episodes} expert-labelled episodes ({demos.n_steps} steps) -> {saved}")
    elif init == "bc":
        from agents.bc import BCOptions, behaviour_clone
        from agents.demonstrations import collect_demonstrations

        if demos is not None:
            print(f"loaded {demos.n_episodes} demonstrations from {args.demos_file}")
        else:
            demos = collect_demonstrations(args.env, args.demos, seed=args.seed + 100_000, config=config,
                                           frames=args.frames or 1, progress=not args.no_progress,
                                           workers=args.workers)
            saved = demos.save(args.demos_file or log_dir / "demos.npz")
            print(f"collected {demos.n_episodes} expert episodes ({len(demos.observations)} steps, "
                  f"success {demos.success_rate:.0%}) -> {saved}")
        options = BCOptions(algo=args.algo, epochs=args.bc_epochs, hyperparams=hyperparams)
        init = behaviour_clone(demos, options, seed=args.seed)
    if init is not None and not isinstance(init, str):
        hist = init.bc_history
        log_dir.mkdir(parents=True, exist_ok=True)
        init.save(log_dir / "bc_model.zip")
        print(f"behaviour cloning: train loss {hist['train_loss'][0]:.4f} -> {hist['train_loss'][-1]:.4f}, "
              f"held-out action MSE {hist['val_action_mse'][hist['best_epoch']]:.4f} "
              f"-> {log_dir / 'bc_model.zip'}")
    vf_warmup = args.vf_warmup
    if vf_warmup is None:
        vf_warmup = 20_000 if init is not None and args.algo == "ppo" else 0
    train(args.algo, args.env, args.timesteps, n_envs=args.n_envs, seed=args.seed, log_dir=log_dir,
          config=config, init=init, hyperparams=hyperparams, eval_freq=args.eval_freq,
          n_eval_episodes=args.eval_episodes, checkpoint_freq=args.checkpoint_freq,
          vf_warmup_steps=vf_warmup, progress_bar=not args.no_progress, frames=args.frames)
    best = log_dir / "best_model.zip"
    print(f"saved {log_dir / 'final_model.zip'}" + (f" (best: {best})" if best.is_file() else "")
          + f"; logs: {log_dir}/progress.csv, TensorBoard: tensorboard --logdir {log_dir}")
    return 0
