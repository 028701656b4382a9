"""What the data scripts (``collect_demos.py``, ``train_bc.py``, ``dagger.py``, ``train_offline.py``) share: a bad
file or argument ends them with one line on stderr and exit status 2, as argparse ends a bad argument."""

from __future__ import annotations

import argparse
import json
import os
import sys
import zipfile
from collections.abc import Sequence
from typing import Any, NoReturn

from fpgym.policies.bc_policy import one_line

FILE_ERRORS: tuple[type[BaseException], ...] = (
    ValueError,
    TypeError,
    KeyError,
    IndexError,
    OSError,
    EOFError,
    zipfile.BadZipFile,
    AssertionError,
    NotImplementedError,
)
"""What a bad file or argument raises, through fpgym, Minari, NumPy, zipfile or json (json's errors are
ValueErrors): each ends a script with exit status 2 and one line on stderr."""


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (``--help`` gives the usage)."""

    def error(self, message: str) -> NoReturn:
        """Prints ``PROG: error: <message>`` on one line and exits 2."""
        print(f"{self.prog}: error: {one_line(message)}", file=sys.stderr)
        sys.exit(2)


def add_dataset_args(parser: argparse.ArgumentParser, what: str = "learn from") -> None:
    """``--env`` (whose default dataset to ``what``), ``--dataset`` and ``--path``: the datasets a learner reads."""
    parser.add_argument("--env", default="fpgym/PumaPolish-v0", help=f"env whose default dataset to {what}")
    parser.add_argument(
        "--dataset",
        nargs="+",
        default=None,
        help="Minari dataset ids (default: fpgym/<EnvName>/expert-train-v0 of --env)",
    )
    parser.add_argument(
        "--path", default=None, help="Minari dataset root (default: $MINARI_DATASETS_PATH or ~/.minari)"
    )


def add_fit_args(
    parser: argparse.ArgumentParser, defaults: Any, per_fit: bool = False, activation: bool = True
) -> None:
    """A behaviour-cloning network's fit settings, defaults from ``defaults`` (a
    :class:`fpgym.learn.bc_training.BCConfig`): ``--ignore``, ``--steps`` (``per_fit``: of each of several fits),
    ``--batch-size``, ``--lr``, ``--hidden``, ``--activation`` (if ``activation``) and ``--seed``; read back by
    :func:`fit_settings`."""
    parser.add_argument(
        "--ignore",
        nargs="*",
        default=[],
        metavar="PART",
        help="parts of the env's observation the network does not see (e.g. q_cmd on the IRB140)",
    )
    parser.add_argument(
        "--steps", type=int, default=defaults.steps, help="gradient steps per fit" if per_fit else "gradient steps"
    )
    parser.add_argument("--batch-size", type=int, default=defaults.batch_size)
    parser.add_argument("--lr", type=float, default=defaults.learning_rate, help="initial learning rate (cosine decay)")
    parser.add_argument("--hidden", type=int, nargs="+", default=list(defaults.hidden), help="hidden layer widths")
    if activation:
        parser.add_argument("--activation", choices=("relu", "tanh"), default=defaults.activation)
    parser.add_argument("--seed", type=int, default=defaults.seed, help="training seed")


def fit_settings(args: argparse.Namespace) -> dict[str, Any]:
    """The ``BCConfig`` fields :func:`add_fit_args`' options set."""
    out = {
        "hidden": tuple(args.hidden),
        "steps": args.steps,
        "batch_size": args.batch_size,
        "learning_rate": args.lr,
        "seed": args.seed,
        "ignore": tuple(args.ignore),
    }
    if hasattr(args, "activation"):
        out["activation"] = args.activation
    return out


def add_eval_args(
    parser: argparse.ArgumentParser, json_help: str = "write the evaluation rows and summary here", workers: bool = True
) -> None:
    """How a learner is scored by the protocol: ``--episodes`` (the first N evaluation seeds), ``--workers`` (local
    processes; ``workers=False``: the script scores in its own process), ``--no-eval`` and ``--json``."""
    from fpgym.eval.protocol import EVAL_SEEDS

    parser.add_argument("--episodes", type=int, default=len(EVAL_SEEDS), help="evaluation seeds to run (first N)")
    if workers:
        parser.add_argument("--workers", type=int, default=1, help="local processes for the evaluation episodes")
    parser.add_argument("--no-eval", action="store_true", help="train and save only")
    parser.add_argument("--json", help=json_help)


def check_eval_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Ends the script in one line (exit 2) on an unknown ``--env`` (with "did you mean") or ``--episodes`` /
    ``--workers`` out of range, before anything is read or trained."""
    from fpgym.eval.protocol import EVAL_SEEDS
    from fpgym.registration import check_env_id

    if not 1 <= args.episodes <= len(EVAL_SEEDS):
        parser.error(f"--episodes must be in 1..{len(EVAL_SEEDS)} (the protocol's evaluation seeds)")
    if getattr(args, "workers", 1) < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    try:
        check_env_id(args.env)
    except ValueError as exc:
        parser.error(str(exc))


def check_writable(path: str, what: str) -> None:
    """Refuses an output path that is a folder, and makes its folder (before anything is trained).

    Raises:
        ValueError: ``path`` is a folder (named with ``what``, e.g. ``--json``).
        OSError: its folder cannot be made.
    """
    from fpgym.tools.outputs import prepare

    if os.path.isdir(path):
        raise ValueError(f"{path}: {what} is a folder")
    prepare(path)


def load_datasets(ids: Sequence[str], root: str | None) -> tuple[list[Any], str]:
    """The Minari datasets ``ids`` under ``root``, each with its env rebuilt once from its checked record
    (:func:`fpgym.learn.demonstrations.recover_env`), all of one env: ``(datasets, env_id)``.

    Raises:
        FileNotFoundError: a dataset that is not there (saying how to write one).
        ValueError: a bad record, or datasets of several envs.
    """
    from fpgym.learn.demonstrations import fpgym_metadata, load, recover_env

    datasets = []
    for dataset_id in ids:
        try:
            dataset = load(dataset_id, root)
        except FileNotFoundError as exc:
            raise FileNotFoundError(f"{exc} (write it with baselines/collect_demos.py, or give --path)") from None
        recover_env(dataset, eval_env=True).close()
        datasets.append(dataset)
    env_ids = sorted({fpgym_metadata(d)["env_id"] for d in datasets})
    if len(env_ids) != 1:
        raise ValueError(f"the datasets come from different envs: {', '.join(env_ids)}")
    return datasets, env_ids[0]


def report(
    rows: list[dict[str, Any]],
    seeds: Sequence[int],
    seconds: float,
    note: str = "",
    json_path: str | None = None,
    record: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Prints the protocol's table of ``rows`` (:func:`fpgym.eval.protocol.summarize`) with its legend, and writes
    ``record`` with the rows and the summary to ``json_path`` (its folder made; ``wrote PATH`` printed).

    Returns:
        The summary.
    """
    from fpgym.eval import protocol
    from fpgym.tools.outputs import prepare, wrote

    summary = protocol.summarize(rows)
    print(protocol.protocol_table(summary))
    print(
        f"\n(mean / IQM [95 % bootstrap CI of the mean] over the evaluation seeds {seeds[0]}–{seeds[-1]} at level "
        f"{'/'.join(sorted({str(r.get('randomize', 'none')) for r in rows}))!r}{'; ' + note if note else ''}; "
        f"{seconds:.0f} s)"
    )
    if json_path:
        with open(prepare(json_path), "w", encoding="utf-8") as f:
            json.dump({**(record or {}), "episodes": rows, "summary": summary}, f, indent=2, default=float)
        wrote(json_path)
    return summary


def refuse(prog: str, exc: BaseException | str) -> int:
    """Prints ``PROG: error: <exc>`` on one line of stderr and returns the exit status 2."""
    print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
    return 2


__all__ = [
    "FILE_ERRORS",
    "OneLineParser",
    "add_dataset_args",
    "add_eval_args",
    "add_fit_args",
    "check_eval_args",
    "check_writable",
    "fit_settings",
    "load_datasets",
    "refuse",
    "report",
]
