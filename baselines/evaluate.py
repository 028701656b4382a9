"""Evaluate policies on fpgym envs and print their scorecards (mean (worst) over episodes).

    python baselines/evaluate.py --env fpgym/PumaPolish-v0 --policy expert
    python baselines/evaluate.py --env all --policy expert pd zero --episodes 2 \\
        --json results/e.json --csv results/e.csv
    python baselines/evaluate.py --policy expert --rerun results/episode.rrd --plots results/plots
    python baselines/evaluate.py --env v0 --episodes 10 --randomize none test --backend ray [--address ADDR]
    python baselines/evaluate.py --protocol [--policy expert zero random] [--env all] --workers 2
    python baselines/evaluate.py --headroom --workers 2 [--docs docs/benchmark.md README.md]

--protocol runs the benchmark protocol (fpgym.eval.protocol): every id (default: the newest version of each, --env
latest; v0, v1 and all name the others) × policy × level (the id's own: none, train, test on -v0; none, train, ood-near,
ood-far on -v1) × the 20 evaluation seeds, and prints mean / interquartile mean [95 % bootstrap CI] per cell.

--headroom runs the headroom report (fpgym.eval.headroom): per id × information track × level, each track's
classical baselines and its privileged reference on the evaluation seeds; it prints the strongest baseline, the
reference and the gap with 95 % intervals, then per track the normalised scores' aggregates over the ids (0: the
expert, 1: the reference, on e3 RMS and on success; rliable, extra ``dev``). --docs FILE [FILE ...] writes the
report into each FILE between the lines ``<!-- headroom:begin -->`` and ``<!-- headroom:end -->``, and its headline
rows between ``<!-- headroom-headline:begin -->`` and ``<!-- headroom-headline:end -->``, wherever FILE has them.

Episodes (env × policy × randomisation level × seed, in that order) run in this process, in --workers local
processes, or as Ray tasks (--backend ray, extra ``ray``); the rows and their order are the same either way.

A saved policy is a run folder of train.py (or its model.zip; fpgym.learn.zoo's exports too), loaded without
unpickling anything, its files checked against the hashes in its run.json. A plain stable-baselines3 zip loads
only by unpickling, which can run code: it is refused unless --trust is given (docs/security.md). A bad file or a
bad argument ends in one line and exit status 2.

Failures are per episode (docs/scaleout.md): every finished row is appended to a JSON-lines rows file as it arrives
(--rows; default beside --json, else beside --csv, as NAME.rows.jsonl, else results/evaluate_rows.jsonl, removed
after a run without failures when neither --json nor --csv was given). An episode that raises,
whose worker dies after --retries reruns, or that overruns --timeout does not stop the others: the JSON/CSV are
written from every finished row, one line names how many failed, the first failure and where the rows are, and the
exit status is 1. --resume skips the episodes whose rows the rows file holds already (same env, policy, seed, level
and env kwargs) and runs the rest. A task asking for more CPUs than the Ray cluster has: one line, exit 2.

Every file written is named on a line ``wrote PATH`` (their folders are made). An option whose extra is not
installed (--plots, --rerun: viz; --backend ray: ray; a saved policy: train) ends in one line naming the extra
before any episode runs.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import pickle
import sys
import zipfile
from collections.abc import Sequence
from typing import Any, NoReturn

from fpgym.eval import headroom, protocol
from fpgym.eval.runner import (
    BACKENDS,
    LEVELS,
    POLICIES,
    JobFailures,
    aggregate,
    job_kwargs,
    markdown_table,
    run_jobs,
    supports,
    why_not,
)
from fpgym.extras import MissingExtraError, require
from fpgym.policies.registry import find
from fpgym.policies.saved_run import TORCH_THREADS_ENV, RunFileError, load_run
from fpgym.policies.versions import ALLOW_ENV
from fpgym.registration import check_env_id, command_line_kwargs, expand_ids
from fpgym.tools.outputs import RESULTS, prepare, wrote
from fpgym.tools.plots import episode_figure
from fpgym.validation import choice_arg, unknown_choice


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--env",
        nargs="+",
        default=None,
        help="env ids, or 'all', 'latest' (the newest version of each), 'v0', 'v1' (default: fpgym/PumaPolish-v0; "
        "with --protocol or --headroom: latest)",
    )
    parser.add_argument(
        "--protocol",
        action="store_true",
        help="the benchmark protocol: every level, the fixed evaluation seeds, mean/IQM/95 %% CI",
    )
    parser.add_argument(
        "--headroom",
        action="store_true",
        help="the headroom report: per id x track x level, the strongest baseline against the privileged reference",
    )
    parser.add_argument(
        "--docs",
        nargs="+",
        metavar="FILE",
        help="--headroom: write its tables into each FILE between its markers (the report between "
        "<!-- headroom:begin/end -->, the headline rows between <!-- headroom-headline:begin/end -->); --protocol: "
        "its per-track tables between <!-- protocol-tracks:begin/end -->",
    )
    parser.add_argument(
        "--policy",
        nargs="+",
        default=None,
        help=f"any of {', '.join(POLICIES)}, or a run folder of train.py or its model.zip "
        "(default: expert; with --protocol: expert zero random)",
    )
    parser.add_argument(
        "--torch-threads",
        type=int,
        default=1,
        help="torch's threads while a saved policy acts, here and in local workers (default 1: "
        "torch's default, one per core, made an episode 5-6x slower on 2 cores)",
    )
    parser.add_argument(
        "--trust",
        action="store_true",
        help="also load a plain stable-baselines3 zip (or a run of fpgym's first format) by "
        "unpickling it: a pickle runs code, so only for files you made (docs/security.md)",
    )
    parser.add_argument(
        "--allow-version-mismatch",
        action="store_true",
        help="evaluate a saved run trained on another version of its env id, on kwargs that resolve "
        "otherwise here, or recording no version, in the id's current version, with a warning "
        "(default: refused; docs/versioning.md)",
    )
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode (then seed+1, ...)")
    parser.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="env kwargs, e.g. --set path=circle force_n=50 (values parsed as Python literals)",
    )
    parser.add_argument("--json", help="write every episode's scorecard and the aggregate here")
    parser.add_argument("--csv", help="write the aggregate table here")
    parser.add_argument(
        "--randomize",
        nargs="+",
        type=choice_arg("level", LEVELS),
        default=None,
        metavar="{" + ",".join(LEVELS) + "}",
        help="randomisation levels of the envs (fpgym.randomization); each is a group of episodes "
        "(default: none; with --protocol: none train test)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=1,
        help="local: parallel processes (not with --rerun); ray: CPUs of a local Ray instance",
    )
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="local processes, or Ray tasks (extra ray; fpgym must be installed on every node)",
    )
    parser.add_argument("--address", help="--backend ray: the cluster (default: $RAY_ADDRESS, else a local instance)")
    parser.add_argument("--rerun", metavar="FILE.rrd", help="record the episodes to this Rerun file (extra viz)")
    parser.add_argument("--plots", metavar="DIR", help="write a PNG per episode (errors and forces over time)")
    parser.add_argument(
        "--rows",
        metavar="FILE.jsonl",
        help="append every finished episode's row here as it arrives (default: beside --json, else "
        f"--csv, as NAME.rows.jsonl; else {DEFAULT_ROWS})",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="skip the episodes whose rows the rows file holds (same env, policy, seed, level, env "
        "kwargs); run the rest",
    )
    parser.add_argument(
        "--retries", type=int, default=3, help="reruns of an episode whose worker process died (default 3)"
    )
    parser.add_argument(
        "--retry-exceptions",
        action="store_true",
        help="also rerun an episode that raised (up to --retries times; off: episodes are deterministic)",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="S",
        help="seconds an episode may run before it is cancelled (default with --workers > 1 or "
        "--backend ray: 60 + 50 x its simulated time)",
    )
    parser.add_argument("--cpus-per-job", type=int, default=1, help="--backend ray: CPUs each episode asks for")
    args = parser.parse_args(argv)
    if args.torch_threads < 1:
        parser.error(f"--torch-threads must be >= 1, got {args.torch_threads}")
    os.environ[TORCH_THREADS_ENV] = str(args.torch_threads)  # read where a saved policy is loaded (workers too)
    if args.allow_version_mismatch:
        os.environ[ALLOW_ENV] = "1"  # read where a saved run is loaded, as the threads are
    if args.retries < 0:
        parser.error(f"--retries must be >= 0, got {args.retries}")
    if args.timeout is not None and not args.timeout > 0:
        parser.error(f"--timeout must be > 0, got {args.timeout}")
    if args.cpus_per_job < 1:
        parser.error(f"--cpus-per-job must be >= 1, got {args.cpus_per_job}")
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.headroom and (args.protocol or args.policy is not None):
        parser.error("--headroom runs its own policies (each track's baselines and reference): no --policy, --protocol")
    if args.docs and not (args.headroom or args.protocol):
        parser.error("--docs writes the headroom report or the protocol's track tables: give --headroom or --protocol")
    for page in args.docs or ():
        if not os.path.isfile(page):
            _fail(f"{page}: no such file")
        with open(page, encoding="utf-8") as f:
            text = f.read()
        if args.headroom and not headroom.has_markers(text):
            _fail(f"{page}: no {headroom.BEGIN} ... {headroom.END} lines to write the report between")
        if args.protocol and protocol.between(text, "", protocol.TRACKS_BEGIN, protocol.TRACKS_END) is None:
            _fail(f"{page}: no {protocol.TRACKS_BEGIN} ... {protocol.TRACKS_END} lines to write the tables between")
    if args.headroom:
        try:
            require("dev", "rliable", what="evaluate.py --headroom (its aggregates)")
        except MissingExtraError as exc:
            _fail(str(exc))
    if args.policy is None:
        args.policy = list(protocol.DEFAULT_POLICIES) if args.protocol else ["expert"]
    if args.env is None:
        args.env = ["latest"] if args.protocol or args.headroom else ["fpgym/PumaPolish-v0"]
    saved = []
    for policy in args.policy:
        if policy in POLICIES:
            continue
        spec = find(policy)
        if spec is not None and spec.name == "*.npz":  # a behaviour-cloned policy: NumPy only, checked here
            from fpgym.policies.bc_policy import BCPolicy

            if not os.path.isfile(policy):
                _fail(f"{policy}: no such file")
            try:
                BCPolicy.load(policy)
            except ValueError as exc:
                _fail(str(exc))
            continue
        if spec is None or spec.pack is None:
            parser.error(unknown_choice("policy", policy, POLICIES, ", a run folder, a model .zip or a BC .npz"))
        if not os.path.exists(policy):
            _fail(f"{policy}: no such file or folder")
        saved.append(policy)
    needs = [
        ("viz", ("matplotlib",), "--plots", args.plots),
        ("viz", ("rerun",), "--rerun", args.rerun),
        ("ray", ("ray",), "--backend ray", args.backend == "ray"),
        ("train", ("torch", "stable_baselines3"), f"the saved policy {saved[0]}" if saved else "", saved),
    ]
    for extra, modules, what, wanted in needs:  # a missing extra: one line, before anything runs
        if wanted:
            try:
                require(extra, *modules, what=what)
            except MissingExtraError as exc:
                _fail(str(exc))
    runs = {}
    for policy in saved:  # a bad, changed or untrusted file: one line, before anything runs
        try:
            runs[policy] = load_run(policy, trust=args.trust)
        except FILE_ERRORS as exc:
            _fail(_why(policy, exc))
    env_ids = expand_ids(args.env)
    for env_id in env_ids:
        try:
            check_env_id(env_id, offer_all=True)
        except ValueError as exc:
            parser.error(str(exc))
    for env_id in env_ids:
        try:  # a level an id does not have (another version's): one line, before anything runs
            protocol.id_levels(env_id, args.randomize)
        except ValueError as exc:
            parser.error(str(exc))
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

        prepare(args.rerun)
        recording = rr.RecordingStream("fpgym")
        recording.save(args.rerun)
    if args.plots:
        os.makedirs(args.plots, exist_ok=True)
    if not (args.protocol or args.headroom) and args.randomize is None:
        args.randomize = ["none"]
    if args.headroom:
        jobs = headroom.headroom_jobs(env_ids, args.randomize)
    elif args.protocol:
        jobs = protocol.protocol_jobs(env_ids, args.policy, args.randomize)
    else:
        jobs = [
            (env_id, policy, args.seed + k, level)
            for env_id in env_ids
            for policy in args.policy
            for level in args.randomize
            for k in range(args.episodes)
            if supports(policy, env_id)
        ]
    for env_id in env_ids:
        for policy in [] if args.headroom else args.policy:
            if not supports(policy, env_id):
                print(f"skipping {policy} on {env_id}: {why_not(policy)}", file=sys.stderr)
    rows_path = args.rows or _default_rows(args.json, args.csv)
    keys = [_job_key(job, env_kwargs) for job in jobs]
    kept = _resume(rows_path, keys) if args.resume else {}
    todo = [k for k in range(len(jobs)) if keys[k] not in kept]
    if args.resume:
        print(f"resuming: {len(jobs) - len(todo)} of {len(jobs)} episodes already in {rows_path}", file=sys.stderr)
    timeout: Any = args.timeout
    if timeout is None and (args.backend == "ray" or args.workers > 1):
        timeout = [default_timeout(jobs[k][0], env_kwargs) for k in todo]
    new: dict[int, tuple[dict[str, Any], Any]] = {}
    failures: list[Any] = []
    for path in (rows_path, args.json, args.csv):  # their folders made before any episode runs
        if path:
            prepare(path)
    fresh = not os.path.exists(rows_path)
    rows_file = open(rows_path, "a", encoding="utf-8")  # noqa: SIM115 - open across the run, closed below

    def write_row(i: int, result: tuple[dict[str, Any], Any]) -> None:
        rows_file.write(json.dumps({"key": json.loads(keys[todo[i]]), "row": result[0]}) + "\n")
        rows_file.flush()

    try:
        results = run_jobs(
            [jobs[k] for k in todo],
            env_kwargs,
            bool(args.plots),
            recording,
            args.workers,
            backend=args.backend,
            address=args.address,
            trust=args.trust,
            on_result=write_row,
            retries=args.retries,
            retry_exceptions=args.retry_exceptions,
            timeout=timeout,
            cpus=args.cpus_per_job,
        )
    except JobFailures as exc:
        results, failures = exc.results, exc.failures
    except FILE_ERRORS as exc:  # a file changed since it was checked, or an impossible resource request
        rows_file.close()
        if fresh and os.path.getsize(rows_path) == 0:
            os.remove(rows_path)  # nothing ran: no empty journal left behind
        _fail(_why("a policy file", exc))
    finally:
        rows_file.close()
    for i, result in enumerate(results):
        if result is not None:
            new[todo[i]] = result
    rows = []
    for k in range(len(jobs)):
        if keys[k] in kept:
            rows.append(kept[keys[k]])
        elif k in new:
            row, traces = new[k]
            rows.append(row)
            if args.plots:
                level = "" if row["randomize"] == "none" else f"_{row['randomize']}"
                policy = os.path.basename(row["policy"]).removesuffix(".zip")
                name = f"{row['env'].replace('/', '_')}_{policy}{level}_seed{row['seed']}.png"
                wrote(
                    episode_figure(
                        traces,
                        os.path.join(args.plots, name),
                        f"{row['env']} · {policy} · randomize={row['randomize']} · seed {row['seed']}",
                    )
                )
    if recording is not None:
        from fpgym.wrappers.rerun_recorder import optimize_rrd

        recording.flush()
        recording.disconnect()
        optimize_rrd(args.rerun)  # compacted: one chunk per logged step and entity merged into few
        wrote(args.rerun)
    table = aggregate(rows)
    if not rows:
        pass
    elif args.headroom:
        report = headroom.report(rows, args.randomize)
        print(report)
        for path in args.docs or ():
            with open(path, encoding="utf-8") as f:
                page = headroom.write_docs(f.read(), rows, args.randomize)
            if page is None:  # the markers went while the episodes ran
                _fail(f"{path}: no {headroom.BEGIN} ... {headroom.END} lines to write the report between")
            with open(path, "w", encoding="utf-8") as f:
                f.write(page)
            wrote(path)
    elif args.protocol:
        summary = protocol.summarize(rows)
        print(protocol.protocol_table(summary))
        print(
            f"\n(mean / IQM [95 % bootstrap CI of the mean] over the evaluation seeds {protocol.EVAL_SEEDS[0]}–"
            f"{protocol.EVAL_SEEDS[-1]}; train on `train`; the headline is each id's own level: "
            "fpgym.registration.headline_level)"
        )
        print("\n" + protocol.track_tables(summary))
        for path in args.docs or ():
            with open(path, encoding="utf-8") as f:
                page = protocol.write_track_tables(f.read(), summary)
            if page is None:  # the markers went while the episodes ran
                _fail(f"{path}: no {protocol.TRACKS_BEGIN} ... {protocol.TRACKS_END} lines to write the tables between")
            with open(path, "w", encoding="utf-8") as f:
                f.write(page)
            wrote(path)
    else:
        print(markdown_table(table))
        print(
            "\n(each cell: mean (worst) over the episodes; worst is the largest, or the smallest for success and "
            "return: docs/glossary.md)"
        )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            extra = {"protocol": protocol.summarize(rows)} if args.protocol and rows else {}
            json.dump({"episodes": rows, "aggregate": table, **extra}, f, indent=2)
        wrote(args.json)
    if args.csv and table:
        with open(args.csv, "w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, fieldnames=list(table[0]))
            writer.writeheader()
            writer.writerows(table)
        wrote(args.csv)
    if failures:
        written = " and ".join(p for p in (args.json, args.csv if table else None) if p)
        print(
            f"evaluate.py: {len(failures)} of {len(jobs)} episodes failed; the first: {failures[0]}; the "
            f"{len(rows)} finished rows are in {rows_path}"
            + (f" (and {written})" if written else "")
            + "; --resume runs only the rest",
            file=sys.stderr,
        )
        return 1
    if not (args.rows or args.json or args.csv):
        os.remove(rows_path)  # a journal only: the run is whole, its table printed
    else:
        wrote(rows_path)
    return 0


DEFAULT_ROWS = os.path.join(RESULTS, "evaluate_rows.jsonl")
"""The rows file without --rows, --json or --csv (under the current folder's ``results/``, which git ignores;
removed after a run without failures)."""


def _default_rows(json_path: str | None, csv_path: str | None) -> str:
    """Beside --json, else --csv: ``NAME.rows.jsonl``; else :data:`DEFAULT_ROWS`."""
    for path in (json_path, csv_path):
        if path:
            return os.path.splitext(path)[0] + ".rows.jsonl"
    return DEFAULT_ROWS


def _job_key(job: Sequence[Any], env_kwargs: dict[str, Any]) -> str:
    """What makes an episode's row, as JSON text: env, policy, seed, level and the env kwargs."""
    env_id, policy, seed, kwargs = job_kwargs(job, env_kwargs)  # type: ignore[arg-type]
    level = kwargs.pop("randomize", "none")
    key = {"env": env_id, "policy": policy, "seed": seed, "randomize": level, "env_kwargs": kwargs}
    return json.dumps(json.loads(json.dumps(key, default=repr)), sort_keys=True)


def _resume(path: str, keys: Sequence[str]) -> dict[str, dict[str, Any]]:
    """The rows of ``path`` that belong to these jobs (by :func:`_job_key`) and are whole (a row naming its job,
    with every scorecard key; the first of repeats). The file is rewritten without the lines that are not whole
    entries (a half-written last line), so that rows appended next start on a line of their own; the rows of
    other jobs (other seeds, env kwargs) stay in it."""
    from fpgym.wrappers.scorecard import SCORECARD_KEYS

    wanted = set(keys)
    kept: dict[str, dict[str, Any]] = {}
    lines: list[str] = []
    if os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            for line in f:
                try:
                    entry = json.loads(line)
                    key, row = json.dumps(entry["key"], sort_keys=True), entry["row"]
                    whole = isinstance(row, dict) and all(k in row for k in ("return", *SCORECARD_KEYS))
                    whole = whole and [row.get(k) for k in ("env", "policy", "seed", "randomize")] == [
                        entry["key"][k] for k in ("env", "policy", "seed", "randomize")
                    ]
                except (ValueError, KeyError, TypeError):
                    continue
                if not whole:
                    continue
                lines.append(line if line.endswith("\n") else line + "\n")
                if key in wanted and key not in kept:
                    kept[key] = row
    tmp = f"{path}.tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.writelines(lines)
    os.replace(tmp, path)
    return kept


def default_timeout(env_id: str, env_kwargs: dict[str, Any]) -> float:
    """An episode's default timeout [s]: 60 s + 50 x its simulated time (a timed task's planned motion, an event
    task's ``max_time_s``), read from the env once per id; 60 s + 50 x 60 s if the env does not say."""
    if env_id not in _SIM_SECONDS:
        import gymnasium as gym

        try:
            env = gym.make(env_id, **{k: v for k, v in env_kwargs.items() if k != "randomize"})
            spec = env.unwrapped.task.spec
            _SIM_SECONDS[env_id] = float(spec.total_s if spec.timed else spec.max_time_s)
            env.close()
        except Exception:  # noqa: BLE001 - the generous fallback
            _SIM_SECONDS[env_id] = 60.0
    return 60.0 + 50.0 * _SIM_SECONDS[env_id]


_SIM_SECONDS: dict[str, float] = {}


FILE_ERRORS = (
    RunFileError,
    ValueError,
    KeyError,
    TypeError,
    OSError,
    EOFError,
    zipfile.BadZipFile,
    pickle.UnpicklingError,
)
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
