"""DAgger with the env's expert as the online teacher, scored by the benchmark protocol (extras ``offline`` and
``train``; logic in ``fpgym/learn/dagger.py``).

    python baselines/collect_demos.py --env fpgym/Irb140Polish-v0 --episodes 20 --path datasets
    python baselines/dagger.py --env fpgym/Irb140Polish-v0 --path datasets --out runs/dagger/Irb140Polish
    python baselines/dagger.py --env fpgym/PumaPolish-v0 --path datasets --rounds 3 --rollouts 2 --workers 2
    python baselines/dagger.py --env fpgym/PumaPolish-v0 --teacher-run runs/puma_sac --rounds 3 --workers 2

Starts from behaviour cloning on the policy observation of the dataset (``--dataset``; default
``fpgym/<EnvName>/expert-train-v0``, which ``collect_demos.py`` records with the policy observation), then runs
``--rounds`` rounds: ``--rollouts`` episodes of the current policy at the dataset's level with the expert riding
along, every visited state labelled with the teacher's action (one expert query per step), the aggregate refitted.
The teacher is the dataset's (the expert whose signals the policy observation carries: ``expert``, or
``expert-wrist`` for a dataset collected with ``collect_demos.py --teacher expert-wrist``), or ``--teacher``.
Each round's policy is saved as ``<out>/round<r>.npz`` (round 0: the behaviour clone; ``train_bc.py --load`` and
``evaluate.py``'s runner take them). Then the expert (and a teacher other than it), round 0 and the last round run
on the protocol's evaluation seeds (the first ``--episodes``) at its reporting level (``test``), and the protocol's
table is printed with each policy's data size and expert queries. ``--json`` writes every row, the summary and the
rounds' log.

With ``--teacher-run RUN`` the teacher is a saved residual run (``train.py``'s folder) instead of a dataset: the
run acts for ``--demos`` episodes at its own training level and kwargs (behaviour cloning on them is round 0), then
the rounds roll out the student, a residual over the run's expert acting as the run did
(``fpgym.residual.observation.ExpertCorrected``), with the run labelling every policy step. The rounds go to
``<out>`` (default ``runs/dagger/<EnvName>-residual``) and are scored beside the run, the expert and the classical
controllers that need no more sensors than the run had.

Torch runs on one thread (``torch.set_num_threads(1)``: on 2 cores shared with the envs more threads are slower).
A bad file or argument ends the script with exit code 2 and one line on stderr, before the first gradient step.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import fpgym  # noqa: F401  (registers the ids)
from fpgym.eval.protocol import EVAL_SEEDS
from fpgym.policies.bc_policy import observed_by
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


def _residual_main(parser: argparse.ArgumentParser, args: argparse.Namespace, config: object) -> int:
    """``--teacher-run``: behaviour cloning and DAgger of a residual run, scored beside the run, the expert and the
    classical controllers that need no more than the run's sensors."""
    from fpgym.learn import dagger
    from fpgym.policies.registry import CLASSICAL, load_residual_run, policy_env_kwargs, supports

    if args.teacher is not None or args.dataset:
        parser.error("--teacher-run is the teacher and its episodes the data: leave out --teacher and --dataset")
    try:
        if args.json:
            check_writable(args.json, "--json")
        spec = load_residual_run(args.teacher_run).spec
        if spec.env != args.env:
            raise ValueError(f"{args.teacher_run} was trained on {spec.env}, not --env {args.env}")
        out = args.out or os.path.join("runs", "dagger", spec.env.split("/")[-1] + "-residual")
        if os.path.isfile(out):
            raise ValueError(f"{out}: --out is a file, not a folder")
        started = time.perf_counter()
        policy = dagger.run_residual(
            args.teacher_run, config, args.demos, out, progress=lambda line: print(line, file=sys.stderr, flush=True)
        )
    except FILE_ERRORS as exc:
        return refuse("dagger.py", exc)
    log = policy.info["dagger"]
    first, last = os.path.join(out, "round0.npz"), os.path.join(out, f"round{config.rounds}.npz")
    print(
        f"residual DAgger of {args.teacher_run}: {log['initial_transitions']} demonstrated policy steps "
        f"({args.demos} episodes), {policy.info['transitions']} after {config.rounds} rounds of {config.episodes} "
        f"episodes, {log['expert_queries']} online teacher queries, {time.perf_counter() - started:.0f} s; saved "
        f"{out}/round*.npz"
    )
    if args.no_eval:
        return 0
    kwargs = {k: v for k, v in spec.env_kwargs.items() if k != "randomize"}
    same_sensors = [
        name
        for name in CLASSICAL
        if not name.startswith("privileged")
        and supports(name, spec.env)
        and all(kwargs.get(k) == v for k, v in policy_env_kwargs(name, spec.env).items())
    ]
    names = {args.teacher_run: f"teacher ({spec.algo} residual run)", first: "bc-residual", last: "dagger-residual"}
    _score(args, spec.env, [*same_sensors, args.teacher_run, first, last], names, kwargs, policy)
    print(
        f"data: bc-residual {log['initial_transitions']} policy steps, 0 online teacher queries; dagger-residual "
        f"{policy.info['transitions']} policy steps, {log['expert_queries']} online teacher queries"
    )
    return 0


def _score(
    args: argparse.Namespace,
    env_id: str,
    policies: list[str],
    names: dict[str, str],
    kwargs: dict[str, object],
    policy: object,
) -> None:
    """The protocol's table of ``policies`` (shown by ``names``) on the first ``--episodes`` evaluation seeds at its
    reporting level, with the learner's record in ``--json``."""
    from fpgym.eval.runner import run_jobs

    seeds = EVAL_SEEDS[: args.episodes]
    started = time.perf_counter()
    jobs = [(env_id, name, s, headline_level(env_id, kwargs)) for name in policies for s in seeds]
    rows = [
        {**row, "policy": names.get(row["policy"], row["policy"])}
        for row, _ in run_jobs(jobs, kwargs, workers=args.workers, progress=False)
    ]
    report(
        rows,
        seeds,
        time.perf_counter() - started,
        f"env kwargs {kwargs}" if kwargs else "",
        args.json,
        {"policy": policies[-1], "info": policy.info},
    )


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    from fpgym.learn.bc_training import BCConfig
    from fpgym.learn.dagger import DAggerConfig

    d, b = DAggerConfig(), BCConfig()
    parser = OneLineParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_dataset_args(parser, "start from")
    parser.add_argument("--out", default=None, help="folder of the rounds' policies (default: runs/dagger/<EnvName>)")
    parser.add_argument("--rounds", type=int, default=d.rounds, help="rollout-and-refit rounds")
    parser.add_argument("--rollouts", type=int, default=d.episodes, help="learner episodes per round")
    parser.add_argument("--seed0", type=int, default=d.seed0, help="first rollout reset seed")
    parser.add_argument(
        "--beta",
        type=float,
        default=d.beta,
        help="round r executes the expert's action with probability beta**r per step (0: never)",
    )
    parser.add_argument(
        "--teacher",
        default=None,
        metavar="POLICY",
        help="the classical controller that labels the rollouts (default: the dataset's teacher, "
        "whose signals the policy observation carries; e.g. privileged: the student never sees the "
        "ground truth, the teacher's labels do); scored beside the expert",
    )
    parser.add_argument(
        "--teacher-run",
        default=None,
        metavar="RUN",
        help="a saved residual run (train.py's folder) as the teacher instead of a dataset: behaviour "
        "cloning on --demos of its episodes, then DAgger, of a residual student over the run's expert "
        "(--dataset, --path, --teacher and --base do not apply)",
    )
    parser.add_argument("--demos", type=int, default=8, help="with --teacher-run: the teacher's episodes of round 0")
    parser.add_argument(
        "--base",
        choices=("none", "expert", "command"),
        default="expert",
        help="'expert' (default): the network gives the change from the expert's previous action (a "
        "signal of the policy observation); 'command': from the last command the robot accepted "
        "(the IRB140's joint targets); 'none': the whole action",
    )
    add_fit_args(parser, b, per_fit=True, activation=False)
    add_eval_args(parser, "write the evaluation rows, summary and rounds here")
    args = parser.parse_args(argv)
    check_eval_args(parser, args)
    try:
        config = DAggerConfig(
            rounds=args.rounds,
            episodes=args.rollouts,
            seed0=args.seed0,
            beta=args.beta,
            teacher=args.teacher,
            bc=BCConfig(**fit_settings(args), observation="policy", label="expert", base=args.base),
        )
    except ValueError as exc:
        parser.error(str(exc))
    from fpgym.learn.demonstrations import default_dataset_id

    if args.teacher_run is not None:
        return _residual_main(parser, args, config)

    try:  # every check of files and arguments before the first gradient step
        if args.json:
            check_writable(args.json, "--json")
        ids = args.dataset or [default_dataset_id(args.env, "train")]
        datasets, env_id = load_datasets(ids, args.path)
        out = args.out or os.path.join("runs", "dagger", env_id.split("/")[-1])
        if os.path.isfile(out):
            raise ValueError(f"{out}: --out is a file, not a folder")
    except FILE_ERRORS as exc:
        return refuse("dagger.py", exc)
    from fpgym.learn import dagger

    started = time.perf_counter()
    try:
        policy = dagger.run(datasets, config, out, progress=lambda line: print(line, file=sys.stderr, flush=True))
    except FILE_ERRORS as exc:
        return refuse("dagger.py", exc)
    log = policy.info["dagger"]
    last = os.path.join(out, f"round{config.rounds}.npz")
    print(
        f"DAgger on {', '.join(ids)}: {log['initial_transitions']} demonstrated transitions, "
        f"{policy.info['transitions']} after {config.rounds} rounds of {config.episodes} episodes, "
        f"{log['expert_queries']} online expert queries, {time.perf_counter() - started:.0f} s; saved "
        f"{out}/round*.npz"
    )
    if args.no_eval:
        return 0
    kwargs = dict(policy.info.get("env_kwargs") or {})
    first = os.path.join(out, "round0.npz")
    teachers = [t for t in (config.teacher, observed_by(policy.info)[0]) if t not in (None, "expert")][:1]
    _score(args, env_id, ["expert", *teachers, first, last], {first: "bc-policy-obs", last: "dagger"}, kwargs, policy)
    print(
        f"data: bc-policy-obs {log['initial_transitions']} transitions, 0 online expert queries; dagger "
        f"{policy.info['transitions']} transitions, {log['expert_queries']} online expert queries"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
