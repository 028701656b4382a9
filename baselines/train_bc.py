"""Behaviour cloning of an expert from its Minari demonstrations, scored by the benchmark protocol (extras
``offline`` and ``train``; logic in ``fpgym/learn/bc_training.py``).

    python baselines/collect_demos.py --env fpgym/PumaPolish-v0 --episodes 10 --path datasets
    python baselines/train_bc.py --env fpgym/PumaPolish-v0 --path datasets --out runs/bc/PumaPolish.npz
    python baselines/train_bc.py --load runs/bc/PumaPolish.npz --episodes 20 --workers 2

Trains an MLP obs → action by MSE on the dataset (``--dataset``; default ``fpgym/<EnvName>/expert-train-v0``, what
``collect_demos.py`` writes at the protocol's training level), saves it (``--out``, a ``.npz`` that
``fpgym.policies.bc_policy.BCPolicy.load`` reads), then runs the expert and the BC policy on the protocol's
evaluation seeds (fpgym.eval.protocol.EVAL_SEEDS, the first ``--episodes``) at its reporting level (``test``) with
the dataset's env kwargs, and prints the protocol's table (mean / IQM [95 % bootstrap CI] over the seeds). ``--load`` skips training and
scores a saved policy; ``--no-eval`` skips the scoring; ``--json`` writes every row and the summary.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import fpgym
from fpgym.eval.protocol import EVAL_SEEDS, REPORT_LEVEL


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    from fpgym.learn.bc_training import BCConfig

    d = BCConfig()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="fpgym/PumaPolish-v0", help="env whose default dataset to learn from")
    parser.add_argument("--dataset", nargs="+", default=None,
                        help="Minari dataset ids (default: fpgym/<EnvName>/expert-train-v0 of --env)")
    parser.add_argument("--path", default=None, help="Minari dataset root (default: $MINARI_DATASETS_PATH or ~/.minari)")
    parser.add_argument("--load", default=None, metavar="MODEL.npz", help="score this saved policy, do not train")
    parser.add_argument("--out", default=None, help="where to save the policy (default: runs/bc/<EnvName>.npz)")
    parser.add_argument("--steps", type=int, default=d.steps, help="gradient steps")
    parser.add_argument("--batch-size", type=int, default=d.batch_size)
    parser.add_argument("--lr", type=float, default=d.learning_rate, help="initial learning rate (cosine decay)")
    parser.add_argument("--hidden", type=int, nargs="+", default=list(d.hidden), help="hidden layer widths")
    parser.add_argument("--activation", choices=("relu", "tanh"), default=d.activation)
    parser.add_argument("--seed", type=int, default=d.seed, help="training seed")
    parser.add_argument("--episodes", type=int, default=len(EVAL_SEEDS), help="evaluation seeds to run (first N)")
    parser.add_argument("--workers", type=int, default=1, help="local processes for the evaluation episodes")
    parser.add_argument("--no-eval", action="store_true", help="train and save only")
    parser.add_argument("--json", help="write the evaluation rows and summary here")
    args = parser.parse_args(argv)
    if not 1 <= args.episodes <= len(EVAL_SEEDS):
        parser.error(f"--episodes must be in 1..{len(EVAL_SEEDS)} (the protocol's evaluation seeds)")
    if args.env not in fpgym.registered_ids():
        parser.error(f"unknown env {args.env!r}; choose one of {', '.join(fpgym.registered_ids())}")
    from fpgym.eval import protocol
    from fpgym.eval.runner import run_jobs
    from fpgym.policies.bc_policy import BCPolicy

    if args.load is not None:
        if not os.path.isfile(args.load):
            parser.error(f"no policy at {args.load}")
        policy = BCPolicy.load(args.load)
        path = args.load
    else:
        from fpgym.learn import bc_training
        from fpgym.learn.demonstrations import default_dataset_id, load

        try:
            config = BCConfig(hidden=tuple(args.hidden), activation=args.activation, steps=args.steps,
                              batch_size=args.batch_size, learning_rate=args.lr, seed=args.seed)
        except ValueError as exc:
            parser.error(str(exc))
        ids = args.dataset or [default_dataset_id(args.env, "train")]
        try:
            datasets = [load(i, args.path) for i in ids]
        except FileNotFoundError as exc:
            parser.error(f"{exc} (write it with baselines/collect_demos.py, or give --path)")
        started = time.perf_counter()
        try:
            policy = bc_training.train(datasets, config, progress=lambda step, loss: print(
                f"step {step}/{config.steps}: minibatch MSE {loss:.4g} (standardised actions)", file=sys.stderr,
                flush=True))
        except ValueError as exc:
            parser.error(str(exc))
        info = policy.info
        path = args.out or os.path.join("runs", "bc", f"{(info['env_id'] or args.env).split('/')[-1]}.npz")
        policy.save(path)
        print(f"trained on {', '.join(ids)}: {info['transitions']} transitions, {config.steps} steps in "
              f"{time.perf_counter() - started:.1f} s, final MSE {info['loss']:.4g} (standardised actions); "
              f"saved {path}")
    env_id = policy.info.get("env_id") or args.env
    if args.no_eval:
        return 0
    kwargs = dict(policy.info.get("env_kwargs") or {})
    seeds = EVAL_SEEDS[: args.episodes]
    started = time.perf_counter()
    jobs = [(env_id, name, s, REPORT_LEVEL) for name in ("expert", path) for s in seeds]  # a .npz: a named policy
    rows = [{**row, "policy": "bc" if row["policy"] == path else row["policy"]}
            for row, _ in run_jobs(jobs, kwargs, workers=args.workers, progress=False)]
    summary = protocol.summarize(rows)
    print(protocol.protocol_table(summary))
    print(f"\n(mean / IQM [95 % bootstrap CI] over the evaluation seeds {seeds[0]}–{seeds[-1]} at level "
          f"{REPORT_LEVEL!r}{', env kwargs ' + str(kwargs) if kwargs else ''}; {time.perf_counter() - started:.0f} s)")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump({"policy": path, "info": policy.info, "episodes": rows, "summary": summary}, f, indent=2,
                      default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
