"""Train a (residual) policy with stable-baselines3 on an fpgym env; ends with expert-vs-learned scorecards.

    python train.py --env fpgym/Irb140Polish-v0 --residual --algo sac --timesteps 20000 --n-envs 2

Writes ``model.zip``, ``checkpoints/``, ``scorecards.json`` and ``scorecards.md`` under ``--out``.

A sweep runs independent trainings, one per combination of the values given to --env, --algo, --seed,
--scale, --policy-period and --randomize, as Ray tasks (extra ``ray``; --address for a cluster), each in its
own folder under --out, and writes sweep.json / sweep.md there:

    python train.py --sweep --env fpgym/PumaPolish-v0 --seed 0 1 2 --scale 0.01 0.02 --out runs/sweep
"""

from __future__ import annotations

import argparse
import sys

from fpgym.training import ALGOS, TrainConfig, run_sweep, sweep_configs, train


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    d = TrainConfig()
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", nargs="+", default=[d.env], help="env id (several with --sweep)")
    p.add_argument("--algo", nargs="+", choices=ALGOS, default=[d.algo])
    p.add_argument("--timesteps", type=int, default=d.timesteps, help="policy steps")
    p.add_argument("--n-envs", type=int, default=d.n_envs, help="parallel envs (SubprocVecEnv when > 1)")
    p.add_argument("--seed", type=int, nargs="+", default=[d.seed])
    p.add_argument("--residual", action=argparse.BooleanOptionalAction, default=d.residual,
                   help="learn a residual over the expert (--no-residual: the whole action)")
    p.add_argument("--scale", type=float, nargs="+", default=[d.scale],
                   help="residual authority (normalised action units)")
    p.add_argument("--policy-period", type=int, nargs="+", default=[d.policy_period], help="env steps per policy step")
    p.add_argument("--randomize", nargs="+", choices=("none", "train", "test"), default=[d.randomize],
                   help="training level")
    p.add_argument("--out", default=d.out, help="output folder (of the sweep's run folders with --sweep)")
    p.add_argument("--eval-episodes", type=int, default=d.eval_episodes, help="held-out test-level episodes")
    p.add_argument("--eval-freq", type=int, default=d.eval_freq, help="steps between scorecard logs")
    p.add_argument("--checkpoint-freq", type=int, default=d.checkpoint_freq, help="steps between checkpoints")
    p.add_argument("--no-progress-bar", action="store_true")
    p.add_argument("--sweep", action="store_true", help="run every combination of the listed values")
    p.add_argument("--backend", choices=("ray", "local"), default="ray",
                   help="--sweep: Ray tasks (default) or one run after another in this process")
    p.add_argument("--address", help="--sweep on Ray: the cluster (default: $RAY_ADDRESS, else a local instance)")
    p.add_argument("--num-cpus", type=int, help="--sweep on a local Ray instance: its CPUs (default: all)")
    a = p.parse_args(argv)
    grid = {"env": a.env, "algo": a.algo, "seed": a.seed, "scale": a.scale, "policy_period": a.policy_period,
            "randomize": a.randomize}
    base = TrainConfig(
        env=a.env[0], algo=a.algo[0], timesteps=a.timesteps, n_envs=a.n_envs, seed=a.seed[0], residual=a.residual,
        scale=a.scale[0], policy_period=a.policy_period[0], randomize=a.randomize[0], out=a.out,
        eval_episodes=a.eval_episodes, eval_freq=a.eval_freq, checkpoint_freq=a.checkpoint_freq,
        progress_bar=not a.no_progress_bar,
    )
    if a.sweep:
        configs = sweep_configs(base, grid)
        print(f"sweep: {len(configs)} runs on the {a.backend} backend", flush=True)
        summaries = run_sweep(configs, a.backend, a.address, a.num_cpus)
        from fpgym.training import sweep_table

        print(sweep_table(summaries))
        return 0
    several = [f"--{k.replace('_', '-')}" for k, v in grid.items() if len(v) > 1]
    if several:
        p.error(f"several values for {', '.join(several)}: add --sweep to run every combination")
    summary = train(base)
    print(summary["table"])
    print(f"\nmodel: {summary['model']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
