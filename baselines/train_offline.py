"""Offline RL on the Minari datasets — d3rlpy's TD3+BC — scored by the benchmark protocol (extras ``offline`` and
``offline-rl``; logic in ``fpgym/learn/offline_rl.py``).

    python baselines/collect_demos.py --env fpgym/Irb140Polish-v0 --episodes 20 --path datasets
    python baselines/collect_demos.py --env fpgym/Irb140Polish-v0 --episodes 20 --noise 1 --seed 1000 --path datasets
    python baselines/train_offline.py --env fpgym/Irb140Polish-v0 --path datasets \\
        --dataset fpgym/Irb140Polish/expert-train-v0 fpgym/Irb140Polish/noisy-train-v0 --out runs/offline/irb.d3

Fits TD3+BC on the datasets' transitions (``--observation policy``, the default: the recorded policy observation,
acting with the expert riding along; ``env``: the env's observation) with the env's rewards, saves it with d3rlpy
(``--out``, a ``.d3`` file), then runs the expert and the policy on the protocol's evaluation seeds (the first
``--episodes``) at its reporting level (``test``) and prints the protocol's table with the data size (transitions;
no online expert queries). ``--json`` writes every row and the summary.

Every check of the datasets runs before the first gradient step; a bad file or argument ends the script with exit
code 2 and one line on stderr.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import fpgym  # noqa: F401  (registers the ids)
from fpgym.eval.protocol import EVAL_SEEDS
from fpgym.registration import headline_level
from fpgym.tools.cli import (
    FILE_ERRORS,
    OneLineParser,
    add_dataset_args,
    add_eval_args,
    check_eval_args,
    check_writable,
    load_datasets,
    refuse,
    report,
)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    from fpgym.extras import require_or_exit

    require_or_exit("train_offline.py", "offline-rl", "d3rlpy", what="train_offline.py")
    require_or_exit("train_offline.py", "offline", "minari", what="train_offline.py")
    from fpgym.learn.offline_rl import OfflineConfig

    d = OfflineConfig()
    parser = OneLineParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_dataset_args(parser)
    parser.add_argument("--out", default=None, help="where to save the model (default: runs/offline/<EnvName>.d3)")
    parser.add_argument("--observation", choices=("env", "policy"), default=d.observation)
    parser.add_argument("--steps", type=int, default=d.steps, help="gradient steps")
    parser.add_argument("--batch-size", type=int, default=d.batch_size)
    parser.add_argument("--alpha", type=float, default=d.alpha, help="TD3+BC's alpha")
    parser.add_argument("--seed", type=int, default=d.seed)
    add_eval_args(parser, workers=False)
    args = parser.parse_args(argv)
    check_eval_args(parser, args)
    try:
        config = OfflineConfig(
            steps=args.steps, batch_size=args.batch_size, alpha=args.alpha, seed=args.seed, observation=args.observation
        )
    except ValueError as exc:
        parser.error(str(exc))
    from fpgym.learn.demonstrations import default_dataset_id

    try:  # the datasets and the output paths, before anything is trained
        ids = args.dataset or [default_dataset_id(args.env, "train")]
        datasets, _ = load_datasets(ids, args.path)
        out = args.out or os.path.join("runs", "offline", f"{args.env.split('/')[-1]}.d3")
        for path, what in ((out, "--out"), (args.json, "--json")):
            if path:
                check_writable(path, what)
        from fpgym.learn import offline_rl
    except (ImportError, *FILE_ERRORS) as exc:
        return refuse("train_offline.py", exc)
    started = time.perf_counter()
    try:
        algo, info = offline_rl.train(
            datasets,
            config,
            progress=lambda step, metrics: print(
                f"step {step}/{config.steps}: " + ", ".join(f"{k} {v:.4g}" for k, v in metrics.items()),
                file=sys.stderr,
                flush=True,
            ),
        )
    except (ImportError, *FILE_ERRORS) as exc:
        return refuse("train_offline.py", exc)
    algo.save(out)
    print(
        f"TD3+BC on {', '.join(ids)} ({config.observation} observation): {info['transitions']} transitions, "
        f"{config.steps} steps in {time.perf_counter() - started:.0f} s; saved {out}"
    )
    if args.no_eval:
        return 0
    from fpgym.eval.runner import run_jobs

    seeds = EVAL_SEEDS[: args.episodes]
    level = headline_level(info["env_id"], info["env_kwargs"])
    started = time.perf_counter()
    rows = [
        row
        for row, _ in run_jobs(
            [(info["env_id"], "expert", s, level) for s in seeds], info["env_kwargs"], workers=1, progress=False
        )
    ]
    rows += offline_rl.evaluate(algo, info, seeds, level)
    report(
        rows,
        seeds,
        time.perf_counter() - started,
        f"td3+bc: {info['transitions']} transitions, 0 online expert queries",
        args.json,
        {"model": out, "info": info},
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
