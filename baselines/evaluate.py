"""Evaluate policies on fpgym envs and print their scorecards (mean (worst) over episodes).

    python baselines/evaluate.py --env fpgym/PumaPolish-v0 --policy expert
    python baselines/evaluate.py --env all --policy expert pd zero --episodes 2 --json results.json --csv results.csv
    python baselines/evaluate.py --policy expert --rerun episode.rrd --plots plots/
    python baselines/evaluate.py --env all --episodes 10 --randomize none test --backend ray [--address ADDR]
    python baselines/evaluate.py --protocol [--policy expert zero random] [--env all] --workers 2

--protocol runs the benchmark protocol (fpgym.eval.protocol): every id (default) × policy × level (none, train, test)
× the 20 evaluation seeds, and prints mean / interquartile mean [95 % bootstrap CI] per cell.

Episodes (env × policy × randomisation level × seed, in that order) run in this process, in --workers local
processes, or as Ray tasks (--backend ray, extra ``ray``); the rows and their order are the same either way.

A saved policy is a run folder of train.py (or its model.zip; fpgym.learn.zoo's exports too), loaded without
unpickling anything, its files checked against the hashes in its run.json. A plain stable-baselines3 zip loads
only by unpickling, which can run code: it is refused unless --trust is given (docs/security.md). A bad file or a
bad argument ends in one line and exit status 2.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import pickle
import sys
import zipfile
from typing import Any, NoReturn

import fpgym
from fpgym.eval import protocol
from fpgym.eval.runner import BACKENDS, LEVELS, POLICIES, aggregate, markdown_table, run_jobs, supports, why_not
from fpgym.policies.registry import find
from fpgym.policies.saved_run import RunFileError, load_run
from fpgym.tools.plots import episode_figure
from fpgym.registration import command_line_kwargs


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", nargs="+", default=None,
                        help="env ids, or 'all' (default: fpgym/PumaPolish-v0; with --protocol: all)")
    parser.add_argument("--protocol", action="store_true",
                        help="the benchmark protocol: every level, the fixed evaluation seeds, mean/IQM/95 %% CI")
    parser.add_argument("--policy", nargs="+", default=None,
                        help=f"any of {', '.join(POLICIES)}, or a run folder of train.py or its model.zip "
                        "(default: expert; with --protocol: expert zero random)")
    parser.add_argument("--trust", action="store_true",
                        help="also load a plain stable-baselines3 zip (or a run of fpgym's first format) by "
                             "unpickling it: a pickle runs code, so only for files you made (docs/security.md)")
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode (then seed+1, ...)")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE",
                        help="env kwargs, e.g. --set path=circle force_n=50 (values parsed as Python literals)")
    parser.add_argument("--json", help="write every episode's scorecard and the aggregate here")
    parser.add_argument("--csv", help="write the aggregate table here")
    parser.add_argument("--randomize", nargs="+", choices=LEVELS, default=None,
                        help="randomisation levels of the envs (fpgym.randomization); each is a group of episodes "
                             "(default: none; with --protocol: none train test)")
    parser.add_argument("--workers", type=int, default=1,
                        help="local: parallel processes (not with --rerun); ray: CPUs of a local Ray instance")
    parser.add_argument("--backend", choices=BACKENDS, default="local",
                        help="local processes, or Ray tasks (extra ray; fpgym must be installed on every node)")
    parser.add_argument("--address", help="--backend ray: the cluster (default: $RAY_ADDRESS, else a local instance)")
    parser.add_argument("--rerun", metavar="FILE.rrd", help="record the episodes to this Rerun file (extra viz)")
    parser.add_argument("--plots", metavar="DIR", help="write a PNG per episode (errors and forces over time)")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.policy is None:
        args.policy = list(protocol.DEFAULT_POLICIES) if args.protocol else ["expert"]
    if args.env is None:
        args.env = ["all"] if args.protocol else ["fpgym/PumaPolish-v0"]
    saved = []
    for policy in args.policy:
        if policy in POLICIES:
            continue
        spec = find(policy)
        if spec is None or spec.pack is None:
            parser.error(f"unknown policy {policy!r}: use one of {POLICIES}, a run folder or a model .zip")
        if not os.path.exists(policy):
            _fail(f"{policy}: no such file or folder")
        saved.append(policy)
    runs = {}
    for policy in saved:  # a bad, changed or untrusted file: one line, before anything runs
        try:
            runs[policy] = load_run(policy, trust=args.trust)
        except FILE_ERRORS as exc:
            _fail(_why(policy, exc))
    env_ids = fpgym.registered_ids() if args.env == ["all"] else args.env
    for env_id in env_ids:
        if env_id not in fpgym.registered_ids():
            parser.error(f"unknown env {env_id!r}; choose one of {', '.join(fpgym.registered_ids())} or all")
    try:
        env_kwargs = command_line_kwargs(args.set, env_ids, "--randomize")
    except ValueError as exc:
        parser.error(str(exc))
    for env_id in env_ids:
        for policy in saved:  # a model that cannot act in this env: one line, before anything runs
            try:
                _check_compatible(runs[policy], policy, env_id, env_kwargs)
            except FILE_ERRORS as exc:
                _fail(_why(policy, exc))
    recording = None
    if args.rerun and (args.workers > 1 or args.backend != "local"):
        parser.error("--rerun records in this process: use the local backend with --workers 1")
    if args.rerun:
        import rerun as rr

        recording = rr.RecordingStream("fpgym")
        recording.save(args.rerun)
    if args.plots:
        os.makedirs(args.plots, exist_ok=True)
    if not args.protocol and args.randomize is None:
        args.randomize = ["none"]
    if args.protocol:
        jobs = protocol.protocol_jobs(env_ids, args.policy, args.randomize or protocol.LEVELS)
    else:
        jobs = [(env_id, policy, args.seed + k, level) for env_id in env_ids for policy in args.policy
                for level in args.randomize for k in range(args.episodes) if supports(policy, env_id)]
    for env_id in env_ids:
        for policy in args.policy:
            if not supports(policy, env_id):
                print(f"skipping {policy} on {env_id}: {why_not(policy)}", file=sys.stderr)
    rows = []
    try:
        results = run_jobs(jobs, env_kwargs, bool(args.plots), recording, args.workers, backend=args.backend,
                           address=args.address, trust=args.trust)
    except FILE_ERRORS as exc:  # a file changed since it was checked, say
        _fail(_why("a policy file", exc))
    for row, traces in results:
        rows.append(row)
        if args.plots:
            level = "" if row["randomize"] == "none" else f"_{row['randomize']}"
            policy = os.path.basename(row["policy"]).removesuffix(".zip")
            name = f"{row['env'].replace('/', '_')}_{policy}{level}_seed{row['seed']}.png"
            episode_figure(traces, os.path.join(args.plots, name),
                           f"{row['env']} · {policy} · randomize={row['randomize']} · seed {row['seed']}")
    if recording is not None:
        from fpgym.wrappers.rerun_recorder import optimize_rrd

        recording.flush()
        recording.disconnect()
        optimize_rrd(args.rerun)  # compacted: one chunk per logged step and entity merged into few
    table = aggregate(rows)
    if args.protocol:
        summary = protocol.summarize(rows)
        print(protocol.protocol_table(summary))
        print(f"\n(mean / IQM [95 % bootstrap CI] over the evaluation seeds {protocol.EVAL_SEEDS[0]}–"
              f"{protocol.EVAL_SEEDS[-1]}; train on `train`, report `test`: fpgym.eval.protocol)")
    else:
        print(markdown_table(table))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            extra = {"protocol": protocol.summarize(rows)} if args.protocol else {}
            json.dump({"episodes": rows, "aggregate": table, **extra}, f, indent=2)
    if args.csv:
        with open(args.csv, "w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, fieldnames=list(table[0]))
            writer.writeheader()
            writer.writerows(table)
    return 0


FILE_ERRORS = (RunFileError, ValueError, KeyError, TypeError, OSError, EOFError, zipfile.BadZipFile,
               pickle.UnpicklingError)
"""What a bad policy file or argument raises (json's errors are ValueErrors): ended in one line, exit 2."""


def _fail(message: str) -> NoReturn:
    """One line on stderr, exit status 2 (argparse's for an error)."""
    print(f"evaluate.py: error: {' '.join(str(message).split())}", file=sys.stderr)
    raise SystemExit(2)


def _why(source: str, exc: BaseException) -> str:
    """An error as one line naming ``source`` (a ValueError of fpgym's names it already)."""
    text = " ".join(str(exc).split())
    if isinstance(exc, ValueError) and not isinstance(exc, (zipfile.BadZipFile, pickle.UnpicklingError)):
        return text
    return f"{source}: {type(exc).__name__}: {text}"


def _check_compatible(run: Any, policy: str, env_id: str, env_kwargs: dict[str, Any]) -> None:
    """Refuses (a ``ValueError`` naming both) a loaded saved policy that cannot act in ``env_id``: a run trained on
    another env, or a model whose observation space does not fit the env's (as the run's wrappers shape it)."""
    import gymnasium as gym

    from fpgym.eval.run_env import make_run_env

    if run.spec is not None:
        if run.spec.env != env_id:
            raise ValueError(f"{policy} was trained on {run.spec.env}, not {env_id}")
        try:
            env = make_run_env(run.spec, {"randomize": "none", **env_kwargs}, scorecard=False)
        except (ValueError, TypeError, KeyError) as exc:  # a record whose settings build no env
            raise ValueError(f"{policy}: its run.json's settings build no env ({_why('the env', exc)})") from None
    else:
        env = gym.make(env_id, **env_kwargs)
    try:
        run.check(env)
    finally:
        env.close()


if __name__ == "__main__":
    sys.exit(main())
