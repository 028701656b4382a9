"""Behaviour cloning of an expert from its Minari demonstrations, scored by the benchmark protocol (extras
``offline`` and ``train``; logic in ``fpgym/learn/bc_training.py``).

    python baselines/collect_demos.py --env fpgym/PumaPolish-v0 --episodes 10 --path datasets
    python baselines/train_bc.py --env fpgym/PumaPolish-v0 --path datasets --out runs/bc/PumaPolish.npz
    python baselines/train_bc.py --load runs/bc/PumaPolish.npz --episodes 20 --workers 2

Trains an MLP obs → action by MSE on the dataset (``--dataset``; default ``fpgym/<EnvName>/expert-train-v0``, what
``collect_demos.py`` writes at the protocol's training level), saves it (``--out``, a ``.npz`` that
``fpgym.policies.bc_policy.BCPolicy.load`` reads), then runs the expert and the BC policy on the protocol's
evaluation seeds (fpgym.eval.protocol.EVAL_SEEDS, the first ``--episodes``) at its reporting level (``test``) with
the dataset's env kwargs, and prints the protocol's table (mean / IQM [95 % bootstrap CI of the mean] over the seeds).
``--load`` skips training and scores a saved policy; ``--no-eval`` skips the scoring; ``--json`` writes every row
and the summary. ``--observation policy`` learns on the recorded policy observation (the policy then acts with the
expert riding along), ``--base expert|command`` makes the network give the change from the expert's previous action
or from the last accepted command, ``--label expert`` learns the expert's labels of a noisy or replay dataset,
``--label residual`` the residual of the runs a replay dataset holds (a residual policy over their expert;
docs/demonstrations.md).

Every check runs before anything is trained or scored: each dataset there and its metadata fpgym's (its env id a
registered fpgym id, its kwargs ones the id takes, the env built from them by fpgym's constructor), a ``--load``
file a complete, consistent BC policy for the env it names, the output paths writable. A bad file or argument
ends the script with exit code 2 and one line on stderr naming the file and what is wrong.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any

import fpgym  # noqa: F401  (registers the ids)
from fpgym.eval.protocol import EVAL_SEEDS
from fpgym.registration import headline_level
from fpgym.tools.cli import (
    FILE_ERRORS,
    OneLineParser,
    add_dataset_args,
    add_eval_args,
    add_fit_args,
    check_eval_args,
    check_writable,
    fit_settings,
    load_datasets,
    refuse,
    report,
)


def _checked_policy(path: str, default_env: str) -> tuple[Any, str, dict[str, Any]]:
    """A saved policy, checked (:meth:`BCPolicy.load`), with the env it names built at the reporting level and held
    against it: ``(policy, env_id, env_kwargs)``."""
    from fpgym.policies.bc_policy import BCPolicy, make_file_env

    policy = BCPolicy.load(path)
    env_id = policy.info.get("env_id") or default_env
    kwargs = dict(policy.info.get("env_kwargs") or {})
    env = make_file_env(env_id, {**kwargs, "randomize": headline_level(env_id, kwargs)}, path)
    try:
        from fpgym.policies.registry import make_policy

        make_policy(path, env, 0).check(env)  # on the policy observation: with its expert riding along
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    finally:
        env.close()
    return policy, env_id, kwargs


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    from fpgym.learn import bc_training
    from fpgym.learn.bc_training import BCConfig

    d = BCConfig()
    parser = OneLineParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_dataset_args(parser)
    parser.add_argument("--load", default=None, metavar="MODEL.npz", help="score this saved policy, do not train")
    parser.add_argument("--out", default=None, help="where to save the policy (default: runs/bc/<EnvName>.npz)")
    add_fit_args(parser, d)
    parser.add_argument(
        "--observation",
        choices=bc_training.OBSERVATIONS,
        default=None,
        help="what the policy sees: the env's observation (default), or the recorded policy "
        "observation (the expert's signals, task-frame errors, history; it then acts with the expert "
        "riding along; the default with --label residual)",
    )
    parser.add_argument(
        "--base",
        choices=bc_training.BASES,
        default=d.base,
        help="'expert': the network gives the change from the expert's previous action (a signal of "
        "the policy observation); 'command': from the last command the robot accepted (the "
        "IRB140's joint targets)",
    )
    parser.add_argument(
        "--label",
        choices=bc_training.LABELS,
        default=d.label,
        help="what it learns: the action the env received, the expert's own action on the step, or "
        "(a replay of residual runs) the runs' residual at each policy step: a residual policy over "
        "their expert",
    )
    add_eval_args(parser)
    args = parser.parse_args(argv)
    check_eval_args(parser, args)
    from fpgym.eval.runner import run_jobs

    # every check of files and arguments, before anything is trained or scored
    try:
        if args.json:
            check_writable(args.json, "--json")
        if args.load is not None:
            policy, env_id, kwargs = _checked_policy(args.load, args.env)
            path = args.load
        else:
            from fpgym.learn.demonstrations import default_dataset_id

            observation = args.observation or ("policy" if args.label == "residual" else d.observation)
            config = BCConfig(**fit_settings(args), observation=observation, label=args.label, base=args.base)
            ids = args.dataset or [default_dataset_id(args.env, "train")]
            datasets, env_id = load_datasets(ids, args.path)
            path = args.out or os.path.join("runs", "bc", f"{env_id.split('/')[-1]}.npz")
            check_writable(path, "--out")
    except FILE_ERRORS as exc:
        return refuse("train_bc.py", exc)
    if args.load is None:
        started = time.perf_counter()
        try:
            policy = bc_training.train(
                datasets,
                config,
                progress=lambda step, loss: print(
                    f"step {step}/{config.steps}: minibatch MSE {loss:.4g} (standardised actions)",
                    file=sys.stderr,
                    flush=True,
                ),
            )
            policy.save(path)
        except FILE_ERRORS as exc:
            return refuse("train_bc.py", exc)
        info = policy.info
        kwargs = dict(info.get("env_kwargs") or {})
        print(
            f"trained on {', '.join(ids)}: {info['transitions']} transitions, {config.steps} steps in "
            f"{time.perf_counter() - started:.1f} s, final MSE {info['loss']:.4g} (standardised actions); "
            f"saved {path}"
        )
    if args.no_eval:
        return 0
    seeds = EVAL_SEEDS[: args.episodes]
    started = time.perf_counter()
    level = headline_level(env_id, kwargs)
    jobs = [(env_id, name, s, level) for name in ("expert", path) for s in seeds]  # a .npz: a named policy
    rows = [
        {**row, "policy": "bc" if row["policy"] == path else row["policy"]}
        for row, _ in run_jobs(jobs, kwargs, workers=args.workers, progress=False)
    ]
    report(
        rows,
        seeds,
        time.perf_counter() - started,
        f"env kwargs {kwargs}" if kwargs else "",
        args.json,
        {"policy": path, "info": policy.info},
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
