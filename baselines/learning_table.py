"""Score trained runs by the benchmark protocol and draw their learning curves.

Each run folder (from train.py) holds its run files (policy.pt, obs_norm.npz, model.zip, run.json with their hashes: a
folder whose files are missing or changed is refused in one line) and learning_curve.csv. Runs are grouped by method
(their folder name without the ``_seed<N>`` suffix); every model is evaluated on the protocol's 20 test-level seeds,
with the classical controllers of the runs' information track beside them on the same seeds
(fpgym.policies.tracks.track_of: ``wrist_sensor=True`` on a PUMA id is ``puma-wrist``; its baselines, the runs'
experts and its privileged references, marked) and the **strongest classical (<track>)** row — per metric the best of
the track's baselines, never a reference, naming which. A table gives per method the number of training runs
(``runs``; "—" for a classical controller: deterministic, nothing trained), the episodes per run, the e3 RMS and e3
max, the lateral offset and the moment error max where the task has them (the insertions; mean / IQM of all the
method's episodes, and a 95 % hierarchical bootstrap CI that resamples runs, then each run's seeds:
fpgym.eval.protocol.run_statistics, so that the spread between training runs counts) and the success rate; a second
table gives per run its learning curve's worst point against its base (step 0: the untrained residual; the largest
e3 RMS ratio and fall of success, fpgym.learn.validation.worst_dip, and whether it holds issue 40's bound of 1.2x
and 0.1) and its last point; a PNG the learning curves (e3 RMS and success of the validation episodes per method).

    python baselines/learning_table.py runs/puma_sac_seed0 runs/puma_sac_seed1 ... [--png docs/learning.png]

A run without learning_curve.csv (an rl_zoo3 export, fpgym.learn.zoo) is scored like any other and left out of the
PNG, which names it; --png with no run that has a curve ends in one line before anything is scored. Every file
written is named on a line ``wrote PATH``. Scoring needs the train extra, --png the viz extra: a missing one ends
in one line naming it, before anything is scored.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import sys

from fpgym.eval import protocol
from fpgym.eval.runner import LEVELS, run_jobs
from fpgym.extras import exit_with, require_or_exit
from fpgym.policies.saved_run import MODEL_FILE, RUN_FILE, TORCH_THREADS_ENV, RunFileError, load_run
from fpgym.policies.tracks import track_of
from fpgym.registration import headline_level, levels_of
from fpgym.tools.outputs import prepare, wrote
from fpgym.validation import choice_arg

CURVE_FILE = "learning_curve.csv"
"""A train.py run's learning curve (full evaluations of its deployed policy on validation seeds,
fpgym.learn.validation); an rl_zoo3 export has none."""
PROG = "learning_table.py"


def _method(folder: str) -> str:
    return re.sub(r"_seed\d+$", "", os.path.basename(os.path.normpath(folder)))


def _mean(value: object) -> float:
    return float(value["mean"]) if isinstance(value, dict) else float(value)


METRICS = (
    ("force_err_rms_n", "e3 RMS [N]", "{:.2f}"),
    ("force_err_max_n", "e3 max [N]", "{:.2f}"),
    ("lateral_offset_m", "lateral offset [m]", "{:.2e}"),
    ("moment_err_max_nm", "moment err max [N·m]", "{:.3f}"),
)
"""The table's columns (a column is "–" for an env whose episodes do not all have it, e.g. the lateral offset of
a surface task), then the success rate."""


def _cell(s: dict, fmt: str) -> str:
    """mean / IQM [95 % CI]."""
    return (
        " / ".join(fmt.format(s[k]) for k in ("mean", "iqm")) + f" [{fmt.format(s['ci_low'])}, "
        f"{fmt.format(s['ci_high'])}]"
    )


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="run folders")
    parser.add_argument(
        "--level",
        default=None,
        type=choice_arg("level", LEVELS),
        metavar="{" + ",".join(LEVELS) + "}",
        help="default: each id's headline level (-v0: test, -v1: train at new seeds)",
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--episodes",
        type=int,
        default=len(protocol.EVAL_SEEDS),
        help="evaluation seeds per model (the protocol's first N)",
    )
    parser.add_argument("--png", help="write the learning curves here")
    parser.add_argument("--json", help="write every episode's row here")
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
        help="also load runs of fpgym's first format (no hashes) by unpickling their model.zip: only "
        "for runs you made (docs/security.md)",
    )
    args = parser.parse_args(argv)
    if args.torch_threads < 1:
        parser.error(f"--torch-threads must be >= 1, got {args.torch_threads}")
    os.environ[TORCH_THREADS_ENV] = str(args.torch_threads)  # read where a saved policy is loaded (workers too)
    if not 1 <= args.episodes <= len(protocol.EVAL_SEEDS):
        parser.error(f"--episodes must be in 1..{len(protocol.EVAL_SEEDS)} (the protocol's evaluation seeds)")
    seeds = protocol.EVAL_SEEDS[: args.episodes]
    require_or_exit(PROG, "train", "torch", "stable_baselines3", what="scoring trained runs")
    if args.png:
        require_or_exit(PROG, "viz", "matplotlib", what="--png")
    runs = []
    for folder in args.runs:  # each run folder checked whole (its files' hashes, obs_norm.npz): one line if bad
        path = os.path.join(folder, MODEL_FILE)
        if not os.path.isdir(folder):
            parser.error(f"{folder}: no such run folder")
        try:
            run = load_run(folder, trust=args.trust)
        except (RunFileError, ValueError, KeyError, TypeError, OSError) as exc:
            parser.error(
                " ".join(str(exc).split())
                if isinstance(exc, ValueError)
                else f"{folder}: {type(exc).__name__}: {' '.join(str(exc).split())}"
            )
        if run.spec is None:
            parser.error(f"{folder} holds no {RUN_FILE}: not a run folder of train.py")
        runs.append((folder, path, run.spec.to_json()))
    curved = [folder for folder, _, _ in runs if os.path.isfile(os.path.join(folder, CURVE_FILE))]
    if args.png and not curved:
        exit_with(
            PROG,
            f"--png: none of the runs has a {CURVE_FILE} (an rl_zoo3 export has none); leave --png out to score them",
        )
    env_ids = sorted({spec["env"] for _, _, spec in runs})
    kwargs_of = {spec["env"]: {k: v for k, v in spec["env_kwargs"].items() if k != "randomize"} for _, _, spec in runs}
    track = {env_id: track_of(env_id, kwargs_of[env_id]) for env_id in env_ids}  # what the runs read
    baselines = {
        env_id: list(
            dict.fromkeys(
                [*track[env_id].baselines_for(env_id)]
                + [
                    spec.get("expert", "expert")
                    for _, _, spec in runs
                    if spec["env"] == env_id and spec.get("expert", "expert") not in track[env_id].references
                ]
            )
        )
        for env_id in env_ids
    }
    classical = {env_id: baselines[env_id] + list(track[env_id].references) for env_id in env_ids}
    level = {env_id: args.level or headline_level(env_id, kwargs_of[env_id]) for env_id in env_ids}
    for env_id in env_ids:
        if level[env_id] not in levels_of(env_id, kwargs_of[env_id]):
            parser.error(f"--level {level[env_id]}: {env_id} has the levels {', '.join(levels_of(env_id))}")
    jobs = [(e, policy, seed, level[e]) for e in env_ids for policy in classical[e] for seed in seeds]
    jobs += [(spec["env"], path, seed, level[spec["env"]]) for _, path, spec in runs for seed in seeds]
    rows = []
    for env_id in env_ids:  # the env's kwargs of its runs (e.g. wrist_sensor=True) for the expert too
        env_jobs = [j for j in jobs if j[0] == env_id]
        rows += [
            row
            for row, _ in run_jobs(env_jobs, kwargs_of[env_id], workers=args.workers, progress=False, trust=args.trust)
        ]
    label = {path: _method(folder) for folder, path, _ in runs}
    for row in rows:
        row["method"] = label.get(row["policy"], row["policy"])
    print("| env | method | runs | episodes per run | " + " | ".join(label for _, label, _ in METRICS) + " | success |")
    print("|---|---|---|---|" + "---|" * len(METRICS) + "---|")
    for env_id in env_ids:
        learned = sorted({r["method"] for r in rows if r["env"] == env_id} - set(classical[env_id]))
        keys = [key for key, _, _ in METRICS if all(math.isfinite(float(r[key])) for r in rows if r["env"] == env_id)]
        stats: dict[str, dict] = {}
        for method in classical[env_id] + learned:
            group = [r for r in rows if r["env"] == env_id and r["method"] == method]
            by_run: dict[str, list[dict]] = {}
            for r in group:  # one training run per model path
                by_run.setdefault(r["policy"], []).append(r)
            per_run = lambda key: [[r[key] for r in g] for g in by_run.values()]  # noqa: E731
            stats[method] = {key: protocol.run_statistics(per_run(key)) for key in keys}
            stats[method].update(
                success=sum(bool(r["success"]) for r in group) / len(group),
                runs="—" if method in classical[env_id] else str(len(by_run)),
                per_run=len(group) // len(by_run),
            )
        best = {  # within the runs' track: its baselines, never a privileged reference
            key: (min if key != "success" else max)(baselines[env_id], key=lambda m: _mean(stats[m][key]))
            for key in (*keys, "success")
        }

        def cells(st: dict, named: bool = False) -> str:
            out = []
            for key, _, fmt in METRICS:
                text = _cell(st[key], fmt) if key in keys else "–"
                out.append(f"{text} ({best[key]})" if named and key in keys else text)
            success = f"{st['success']:.2f}" + (f" ({best['success']})" if named else "")
            return " | ".join(out + [success])

        name = env_id.removeprefix("fpgym/")
        for method in classical[env_id]:
            st = stats[method]
            shown = f"{method} (reference)" if method in track[env_id].references else method
            print(f"| {name} | {shown} | — | {st['per_run']} | {cells(st)} |")
        b = {key: stats[m][key] for key, m in best.items()}
        print(
            f"| {name} | **strongest classical ({track[env_id].name})** | — | {len(seeds)} | {cells(b, named=True)} |"
        )
        for method in learned:
            st = stats[method]
            print(f"| {name} | {method} | {st['runs']} | {st['per_run']} | {cells(st)} |")
    print(
        "\n(mean / IQM [95 % CI of the mean] of the episodes; the CI resamples training runs, then seeds within each "
        "run; strongest classical: per metric the best classical baseline of the runs' information track, named; "
        "the track's privileged references beside it, never among them: fpgym.policies.tracks)"
    )
    curves: dict[str, list[tuple[str, list[dict[str, float]]]]] = {}
    for folder in curved:
        with open(os.path.join(folder, CURVE_FILE), encoding="utf-8") as f:
            rows_ = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
        if rows_:
            curves.setdefault(_method(folder), []).append((os.path.basename(os.path.normpath(folder)), rows_))
    if curves:
        from fpgym.learn.validation import MAX_DIP_RATIO, MAX_SUCCESS_DROP, curve_holds, worst_dip

        print(
            "\n| method | run | points | base e3 RMS [N] · success | worst e3 RMS / base | worst success fall | "
            f"holds ({MAX_DIP_RATIO:g}x, {MAX_SUCCESS_DROP:g}) | last e3 RMS / base · success |"
        )
        print("|---|---|---|---|---|---|---|---|")
        for method, runs_ in curves.items():
            for name, curve in runs_:
                ratio, drop = worst_dip(curve)
                base, last = curve[0], curve[-1]
                print(
                    f"| {method} | {name} | {len(curve)} | {base['force_err_rms_n']:.2f} · {base['success']:.2f} | "
                    f"{ratio:.2f} | {drop:.2f} | {'yes' if curve_holds(curve) else '**no**'} | "
                    f"{last['force_err_rms_n'] / base['force_err_rms_n']:.2f} · {last['success']:.2f} |"
                )
        print(
            "\n(the learning curves: full episodes of the deployed policy on validation seeds at the headline level, "
            "every eval_freq policy steps, warm-ups counted; step 0 is the untrained residual, i.e. its base)"
        )
    if args.json:
        prepare(args.json)
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(rows, f, indent=2, default=float)
        wrote(args.json)
    if args.png:
        from fpgym.tools.plots import validation_curves_figure

        without = [folder for folder, _, _ in runs if folder not in curved]
        if without:
            print(f"not in {args.png} (no {CURVE_FILE}): {', '.join(without)}", file=sys.stderr)
        prepare(args.png)
        path = validation_curves_figure(
            {method: [curve for _, curve in runs_] for method, runs_ in curves.items()},
            args.png,
            title=f"{', '.join(env_ids)}: validation episodes at the headline level; dashed: the base (step 0)",
        )
        wrote(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
