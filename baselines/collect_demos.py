"""Record the experts' episodes as Minari datasets (extra ``offline``; logic in ``fpgym/learn/demonstrations.py``).

    python baselines/collect_demos.py --env fpgym/PumaPolish-v0 --episodes 10 --path datasets
    python baselines/collect_demos.py --env all --episodes 20 --level train --seed 0
    python baselines/collect_demos.py --env fpgym/PumaPolish-v0 --episodes 10 --set wrist_sensor=True \\
        --teacher expert-wrist                  # fpgym/PumaPolish/expert-wrist-train-v0

Mixed-quality datasets per id (D4RL's and Minari's kinds): ``expert-*`` (default), ``noisy-*`` (``--noise``: the
expert's actions plus Gaussian noise) and ``replay-*`` (``--actors``: other policies act, e.g. the rounds of
``dagger.py``; the expert labels every step). Every step also records the expert's own action and, unless
``--no-policy-observation``, the policy observation (the expert's signals, task-frame errors, ``--history`` steps of
history; docs/demonstrations.md). ``--teacher`` names the classical controller that plays the expert's part (acts,
labels, rides along): ``expert`` by default, or another the id takes (``expert-wrist`` on the PUMA, ``privileged``).

    python baselines/collect_demos.py --env fpgym/Irb140Polish-v0 --episodes 20 --noise 1 --seed 1000
    python baselines/collect_demos.py --env fpgym/Irb140Polish-v0 --episodes 20 --seed 2000 \\
        --actors runs/dagger/Irb140Polish/round0.npz runs/dagger/Irb140Polish/round1.npz

One dataset per id, ``fpgym/<EnvName>/<kind>-<level>-v0`` by default, under ``--path`` (default: Minari's root,
``$MINARI_DATASETS_PATH`` or ``~/.minari/datasets``). Episode i is reset with seed ``--seed + i`` at ``--level``
(default ``train``: the protocol trains there and reports on ``test``); the protocol's evaluation seeds are refused.
Each episode's scorecard is in its Minari episode metadata. Prints, per dataset, its id, episodes, steps, the
success rate and e3 RMS of its episodes, and where it is on disk.

Every check (ids, kwargs and their values, seeds, dataset ids free) runs for every env before the first episode;
a dataset is written under a hidden folder of the root and renamed to its id once complete. A bad argument ends
the script with exit code 2 and one line on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import fpgym
from fpgym.eval.protocol import TRAIN_LEVEL
from fpgym.learn.demonstrations import HISTORY, LEVELS
from fpgym.policies.bc_policy import one_line
from fpgym.registration import command_line_kwargs
from fpgym.tools.cli import FILE_ERRORS, OneLineParser

FILE_ERRORS = (*FILE_ERRORS, json.JSONDecodeError)
"""And a bad dataset root's JSON (:data:`fpgym.tools.cli.FILE_ERRORS`)."""


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = OneLineParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", nargs="+", default=["fpgym/PumaPolish-v0"], help="env ids, or 'all'")
    parser.add_argument("--episodes", type=int, default=10, help="episodes per env")
    parser.add_argument("--level", choices=LEVELS, default=TRAIN_LEVEL, help="randomisation level of the episodes")
    parser.add_argument("--seed", type=int, default=0, help="reset seed of the first episode (then seed+1, ...)")
    parser.add_argument(
        "--path", default=None, help="Minari dataset root (default: $MINARI_DATASETS_PATH or ~/.minari)"
    )
    parser.add_argument(
        "--id", default=None, help="dataset id (one env only; default fpgym/<EnvName>/expert-<level>-v0)"
    )
    parser.add_argument(
        "--set", nargs="*", default=[], metavar="KEY=VALUE", help="env kwargs, e.g. --set wrist_sensor=True"
    )
    parser.add_argument(
        "--noise",
        type=float,
        default=0.0,
        help="a noisy-* dataset: Gaussian noise added to the expert's actions, its standard deviation "
        "in units of the expert's additive residual authority (0.03 PUMA, 3e-4 IRB140)",
    )
    parser.add_argument(
        "--actors",
        nargs="+",
        default=None,
        metavar="POLICY",
        help="a replay-* dataset: these policies act (names, BC .npz files or residual run folders, "
        "episode i by actor i %% n), the expert labels every step",
    )
    parser.add_argument(
        "--teacher",
        default="expert",
        metavar="POLICY",
        help="the classical controller that acts and labels (default expert; e.g. expert-wrist, "
        "whose wrist sensor is added to the env kwargs)",
    )
    parser.add_argument("--history", type=int, default=HISTORY, help="the policy observation's history (steps)")
    parser.add_argument(
        "--no-policy-observation",
        action="store_true",
        help="do not record the policy observation (the expert's action is recorded anyway)",
    )
    args = parser.parse_args(argv)
    if args.noise and args.actors:
        parser.error("--noise and --actors make different datasets (noisy-*, replay-*): give one")
    quality = "replay" if args.actors else ("noisy" if args.noise else "expert")
    options = {
        "policy_observation": not args.no_policy_observation,
        "history": args.history,
        "noise": args.noise,
        "actors": args.actors,
        "teacher": args.teacher,
    }
    env_ids = fpgym.registered_ids() if args.env == ["all"] else args.env
    for env_id in env_ids:
        if env_id not in fpgym.registered_ids():
            parser.error(f"unknown env {env_id!r}; choose one of {', '.join(fpgym.registered_ids())} or all")
    if len(set(env_ids)) != len(env_ids):
        parser.error(f"an env is named twice in --env {' '.join(env_ids)}")
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.id is not None and len(env_ids) != 1:
        parser.error("--id names one dataset: give one --env")
    try:
        env_kwargs = command_line_kwargs(args.set, env_ids, "--level")
    except ValueError as exc:
        parser.error(str(exc))
    from fpgym.learn.demonstrations import check_collection, collect, summary

    for env_id in env_ids:  # every check (ids, kwargs and their values, seeds, free dataset ids) before any episode
        try:
            check_collection(
                env_id,
                args.episodes,
                args.level,
                args.seed,
                args.id,
                env_kwargs,
                args.path,
                quality=quality,
                noise=args.noise,
                history=args.history,
                teacher=args.teacher,
            )
        except FILE_ERRORS as exc:
            print(f"collect_demos.py: error: {env_id}: {one_line(exc)}", file=sys.stderr)
            return 2
    print("| dataset | episodes | steps | success | e3 RMS [N] mean (min / median / max) | seconds | path |")
    print("|---|---|---|---|---|---|---|")
    for env_id in env_ids:
        started = time.perf_counter()
        try:
            dataset = collect(env_id, args.episodes, args.level, args.seed, args.id, env_kwargs, args.path, **options)
        except FILE_ERRORS as exc:
            print(f"collect_demos.py: error: {env_id}: {one_line(exc)}", file=sys.stderr)
            return 2
        s = summary(dataset)
        low, median, high = s["force_err_rms_n_range"]
        print(
            f"| {s['id']} | {s['episodes']} | {s['steps']} | {s['success']:.2f} | {s['force_err_rms_n']:.3g} "
            f"({low:.3g} / {median:.3g} / {high:.3g}) | "
            f"{time.perf_counter() - started:.1f} | {s['path']} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
