"""Sweeps of training runs (``train.py --sweep``): every combination of the settings given, one run each, on Ray
tasks or one after another in this process.

A sweep (:func:`run_sweep`) collects each run's outcome: a failed run (:class:`RunFailure`) stops none of the
others, the sweep's files (``sweep.json`` / ``sweep.md``) are written from every finished run, a retried run
continues from its last checkpoint (:mod:`fpgym.learn.rl_training`), and ``resume`` skips the runs already complete
(:func:`finished_run`; docs/scaleout.md, "Failures, retries, timeouts, resuming (training sweeps)").

Imported only by ``train.py`` and the training tests (never by ``import fpgym``): it imports torch through
stable-baselines3.
"""

from __future__ import annotations

import itertools
import json
import os
import shutil
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

from fpgym.eval.job_hook import read_hook
from fpgym.eval.runner import error_line
from fpgym.learn.rl_training import (
    SWEEP_TOKEN,
    TrainConfig,
    WorkerDiedError,
    checkpoint_step,
    comparable_config,
    empty_staging,
    settle_staging,
    train,
    train_into,
)
from fpgym.policies.saved_run import (
    MODEL_FILE,
    RunFileError,
    RunLock,
    begin_run,
    load_run,
    publish_run,
)

SWEPT = ("env", "algo", "seed", "scale", "policy_period", "randomize")
"""The settings a sweep may vary (``train.py --sweep``)."""


def sweep_configs(base: TrainConfig, grid: dict[str, Sequence[Any]]) -> list[TrainConfig]:
    """The runs of a sweep: ``base`` with every combination of the ``grid``'s values (keys from :data:`SWEPT`),
    each writing to its own folder under ``base.out``, named after its env, algorithm, seed and every other
    setting that varies (e.g. ``runs/sweep/PumaPolish-v0_sac_seed1_scale0.02``)."""
    unknown = set(grid) - set(SWEPT)
    if unknown:
        raise ValueError(f"a sweep varies only {SWEPT}, not {sorted(unknown)}")
    keys = list(grid)
    configs = []
    for values in itertools.product(*(grid[k] for k in keys)):
        setting = dict(zip(keys, values))
        # the settings base took from its env's defaults are taken again from this run's env
        cfg = replace(base, **{**{k: None for k in base.defaulted}, **setting, "defaulted": ()})
        name = [cfg.env.split("/")[-1], cfg.algo, f"seed{cfg.seed}"]
        name += [
            f"{k.replace('_', '')}{setting[k]}" for k in keys if k not in ("env", "algo", "seed") and len(grid[k]) > 1
        ]
        configs.append(replace(cfg, out=os.path.join(base.out, "_".join(name))))
    return configs


def sweep_table(summaries: Sequence[dict[str, Any]]) -> str:
    """Markdown table of a sweep: per run, expert vs learned force-error RMS and position-error max (means over
    the held-out test episodes) and the success rate."""
    lines = [
        "| run | expert e3 RMS [N] | learned e3 RMS [N] | expert e1 max [m] | learned e1 max [m] | learned success |",
        "|---|---|---|---|---|---|",
    ]
    for summary in summaries:
        by = {row["policy"]: row for row in summary["aggregate"]}
        e, lrn = by["expert"], by["learned"]
        lines.append(
            f"| {os.path.basename(summary['config']['out'])} | {e['force_err_rms_n_mean']:.3g} | "
            f"{lrn['force_err_rms_n_mean']:.3g} | {e['pos_err_max_m_mean']:.3g} | "
            f"{lrn['pos_err_max_m_mean']:.3g} | {lrn['success_mean']:.2f} |"
        )
    return "\n".join(lines)


def run_name(cfg: TrainConfig) -> str:
    """A run in words, every setting a sweep may vary: ``fpgym/PumaPolish-v0 · sac · seed 1 · scale 0.02 ·
    policy_period 10 · randomize train``."""
    return (
        f"{cfg.env} · {cfg.algo} · seed {cfg.seed} · scale {cfg.scale:g} · policy_period {cfg.policy_period} · "
        f"randomize {cfg.randomize}"
    )


def default_timeout(cfg: TrainConfig) -> float:
    """A run's default timeout [s] (``train.py --sweep --backend ray``): 120 s + 0.1 s per policy step + 60 s
    per evaluation episode (``3 × eval_episodes``: the start point's, the expert's and the learned policy's).
    0.1 s per step is three times the slowest rate measured (a tiny IRB140 SAC run at 32 policy steps/s on a loaded
    2-core machine; PumaPolish trains at ≈ 360/s): a frozen or deadlocked worker is cancelled, a slow one is not."""
    return 120.0 + 0.1 * int(cfg.timesteps) + 60.0 * 3 * int(cfg.eval_episodes)


def finished_run(cfg: TrainConfig) -> dict[str, Any] | None:
    """The summary of ``cfg``'s run if its folder holds it complete and valid — ``run.json``'s checks pass (the
    loader's own: :func:`fpgym.policies.saved_run.load_run`), its ``scorecards.json`` is readable and was written
    with these settings — else ``None`` when there is no run there (or a bad one, with ``cfg.overwrite``: it is
    trained again and replaces it).

    Raises:
        RunFileError: a run folder that fails its checks or holds a run of other settings (without
            ``cfg.overwrite``): never skipped, never replaced unasked.
    """
    out = cfg.out
    if not os.path.isfile(os.path.join(out, "run.json")):
        return None
    try:
        load_run(out)
        with open(os.path.join(out, "scorecards.json"), encoding="utf-8") as f:
            summary = json.load(f)
        if not (
            isinstance(summary, dict)
            and isinstance(summary.get("aggregate"), list)
            and isinstance(summary.get("config"), dict)
        ):
            raise RunFileError(f"{out}: scorecards.json is not a run's summary")
    except (RunFileError, OSError, ValueError) as exc:
        if cfg.overwrite:
            return None
        raise RunFileError(
            f"{out} holds a run that fails its checks ({error_line(exc)}): pass --overwrite to train it again"
        ) from None
    have, want = comparable_config(summary["config"]), comparable_config(cfg)
    if have != want:
        if cfg.overwrite:
            return None
        diff = ", ".join(
            f"{k} {have.get(k)!r}, not {want.get(k)!r}"
            for k in sorted(set(have) | set(want))
            if have.get(k) != want.get(k)
        )
        raise RunFileError(f"{out} holds a run of other settings ({diff}): pass --overwrite to replace it")
    summary["model"] = os.path.join(out, MODEL_FILE)
    summary["config"]["out"] = out
    return summary


@dataclass(frozen=True)
class RunFailure:
    """A run of a sweep that did not finish: its index in the sweep's configs, its config, what happened
    (``kind``: ``"error"`` — it raised; ``"crashed"`` — its worker process (or a vector-env worker) died, after the
    retries; ``"timeout"`` — cancelled at its timeout), the error in one line, and the step of the checkpoint kept
    in its ``<out>.partial`` for ``--resume`` (``None``: nothing kept, the staging folder removed)."""

    index: int
    config: TrainConfig
    kind: str
    error: str
    kept_step: int | None = None

    def __str__(self) -> str:
        kept = (
            ""
            if self.kept_step is None
            else (f" (its checkpoint at step {self.kept_step} is kept in {os.path.abspath(self.config.out)}.partial)")
        )
        return f"{run_name(self.config)}: {self.error}{kept}"


class SweepFailures(RuntimeError):
    """Raised by :func:`run_sweep` once every run has ended and ``sweep.json`` / ``sweep.md`` are written, when some
    runs did not finish.

    Attributes:
        summaries: per config, the run's summary (``None`` where it failed).
        failures: the failed runs (:class:`RunFailure`), in the order of the configs.
        root: the folder of the sweep's files.
    """

    def __init__(self, summaries: list[dict[str, Any] | None], failures: list[RunFailure], root: str) -> None:
        self.summaries, self.failures, self.root = summaries, failures, root
        super().__init__(f"{len(failures)} of {len(summaries)} runs failed: " + "; ".join(map(str, failures)))


def _holds_token(staging: str, token: str) -> bool:
    try:
        with open(os.path.join(staging, SWEEP_TOKEN), encoding="utf-8") as f:
            return f.read().strip() == token
    except OSError:
        return False


def _train_task(
    config: dict[str, Any], staging: str, token: str, hook: str | None = None, retry_exceptions: bool = False
) -> dict[str, Any]:
    """A Ray task: one training run. When its worker reaches the driver's staging folder (it holds the driver's
    ``token``: the same machine, or a shared filesystem) the run trains there, in place, and a retry continues
    from its newest checkpoint; returns the summary. Else it trains in a scratch folder named after the token on
    its node (a retry on the same node continues from its checkpoint, on another starts again), and returns the
    summary and every file of the run (path relative to the run's folder → bytes), which :func:`ray_sweep` writes
    into the staging folder."""
    import tempfile

    import fpgym as _  # noqa: F401  (registers the ids in this worker process)

    cfg = TrainConfig(**{**config, "progress_bar": False})
    if _holds_token(staging, token):
        return {"summary": train_into(cfg, staging, resume=True, hook=hook), "files": None}
    scratch = os.path.join(tempfile.gettempdir(), f"fpgym-run-{token}")
    os.makedirs(scratch, exist_ok=True)
    try:
        summary = train_into(cfg, scratch, resume=True, hook=hook)
        files = {}
        for root, _dirs, names in os.walk(scratch):
            for name in names:
                full = os.path.join(root, name)
                with open(full, "rb") as f:
                    files[os.path.relpath(full, scratch)] = f.read()
    except Exception:
        if not retry_exceptions:  # no retry comes: nothing to continue from
            shutil.rmtree(scratch, ignore_errors=True)
        raise
    shutil.rmtree(scratch, ignore_errors=True)
    return {"summary": summary, "files": files}


def ray_sweep(
    configs: Sequence[TrainConfig],
    address: str | None = None,
    num_cpus: int | None = None,
    on_done: Callable[[TrainConfig], Any] | None = None,
    *,
    resume: bool = False,
    retries: int = 3,
    retry_exceptions: bool = False,
    timeout: float | Sequence[float] | None = None,
    hook: str | None = None,
    failures: list[RunFailure] | None = None,
) -> list[dict[str, Any] | None]:
    """Independent training runs as Ray tasks (:func:`fpgym.eval.scaleout.ray_map`), each asking for ``n_envs``
    CPUs; every run's folder is published as soon as it finishes. Returns the runs' summaries
    (``scorecards.json``'s content, ``model`` pointing at the local copy), in the order of ``configs``.

    The CPUs are checked against the cluster before any folder is made (:class:`ResourceError`). The driver holds
    every run's lock and makes its staging folder ``<out>.partial`` (with a token, :data:`SWEEP_TOKEN`); the tasks
    take no lock, so a retried task is never refused. Failures are per run: a run that raises, whose worker dies
    past ``retries`` or that overruns its ``timeout`` does not stop the others; its staging folder is kept when it
    holds a checkpoint, else removed (:func:`settle_staging`).

    Args:
        configs: one per run; their ``out`` folders must differ.
        address, num_cpus: where to run (:func:`fpgym.eval.scaleout.init`).
        on_done: called with each run's config when its folder is published.
        resume: keep a leftover staging folder (its run continues from its checkpoint).
        retries, retry_exceptions, timeout: :func:`fpgym.eval.scaleout.ray_map`'s (per run).
        hook: the job hook's value (:mod:`fpgym.eval.job_hook`), shipped to every task.
        failures: the failed runs are appended here (:class:`RunFailure`), their summaries left ``None``. Without
            it, :class:`SweepFailures` is raised once every run has ended.
    """
    import uuid

    from fpgym.eval import scaleout

    outs = [os.path.abspath(c.out) for c in configs]
    if len(set(outs)) != len(outs):
        raise ValueError("every run of a sweep needs its own output folder")
    cpus = [max(int(c.n_envs), 1) for c in configs]
    scaleout.init(address, num_cpus)
    scaleout.check_resources(cpus)
    locks, stagings, tokens = [], [], []
    summaries: list[dict[str, Any] | None] = [None] * len(configs)
    published: set[int] = set()
    found: list[RunFailure] = []
    try:
        for cfg in configs:  # every run folder locked, and checked, before any run starts
            locks.append(RunLock(cfg.out).acquire())
            stagings.append(begin_run(cfg.out, cfg.overwrite, keep=resume))
            tokens.append(uuid.uuid4().hex)
            with open(os.path.join(stagings[-1], SWEEP_TOKEN), "w", encoding="utf-8") as f:
                f.write(tokens[-1])

        def write(k: int, result: dict[str, Any]) -> None:
            out, staging = configs[k].out, stagings[k]
            if result["files"] is not None:  # trained in a scratch folder of another node: its files
                empty_staging(staging)
                for rel, content in result["files"].items():
                    path = os.path.normpath(os.path.join(staging, rel))
                    if os.path.commonpath([path, staging]) != staging:
                        raise ValueError(f"a run's file {rel!r} lies outside its folder")
                    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
                    with open(path, "wb") as f:
                        f.write(content)
            os.remove(os.path.join(staging, SWEEP_TOKEN))
            summary = result["summary"]
            summary["model"] = os.path.join(out, MODEL_FILE)
            summary["config"]["out"] = out
            with open(os.path.join(staging, "scorecards.json"), "w", encoding="utf-8") as f:
                json.dump(summary, f, indent=2, default=float)  # with this machine's paths
            publish_run(staging, out)
            published.add(k)
            summaries[k] = summary
            if on_done is not None:
                on_done(configs[k])

        task_failures: list[Any] = []
        calls = [(asdict(c), stagings[k], tokens[k], hook, retry_exceptions) for k, c in enumerate(configs)]
        scaleout.ray_map(
            _train_task,
            calls,
            num_cpus=cpus,
            on_result=write,
            retries=retries,
            retry_exceptions=retry_exceptions,
            timeout=timeout,
            failures=task_failures,
        )
        for failure in task_failures:
            k = failure.index
            published.add(k)  # settled here
            found.append(RunFailure(k, configs[k], failure.kind, failure.error, settle_staging(stagings[k])))
    finally:
        for k, staging in enumerate(stagings):  # interrupted (an error in the driver): checkpoints kept
            if k not in published:
                settle_staging(staging)
        for lock in locks:
            lock.release()
    if failures is not None:
        failures.extend(found)
    elif found:
        raise SweepFailures(summaries, found, _sweep_root(configs))
    return summaries


def _sweep_root(configs: Sequence[TrainConfig]) -> str:
    return os.path.dirname(os.path.abspath(configs[0].out)) if configs else os.path.abspath(".")


def _local_run(
    k: int, cfg: TrainConfig, resume: bool, retries: int, retry_exceptions: bool, hook: str | None
) -> tuple[dict[str, Any] | None, RunFailure | None]:
    """One run of a local sweep, in this process: a dead vector-env worker (:class:`WorkerDiedError`) is retried
    up to ``retries`` times, an exception only with ``retry_exceptions``; a retry continues from the run's
    newest checkpoint."""
    crashes = raised = 0
    again = resume
    staging = os.path.abspath(cfg.out).rstrip(os.sep) + ".partial"
    while True:
        try:
            return train(cfg, resume=again, hook=hook), None
        except WorkerDiedError as exc:
            crashes += 1
            if crashes > retries:
                error = f"{error_line(exc)} (after {retries} retries)"
                return None, RunFailure(k, cfg, "crashed", error, checkpoint_step(staging))
        except Exception as exc:  # noqa: BLE001 - every run's outcome is collected
            raised += 1
            if not (retry_exceptions and raised <= retries):
                return None, RunFailure(k, cfg, "error", error_line(exc), checkpoint_step(staging))
        again = True


def write_sweep(root: str, summaries: Sequence[dict[str, Any] | None], failures: Sequence[RunFailure] = ()) -> None:
    """``sweep.json`` / ``sweep.md`` in ``root``: every finished run (:func:`sweep_table`) and the failed ones."""
    done = [s for s in summaries if s is not None]
    table = sweep_table(done)
    failed = [
        {
            "run": run_name(f.config),
            "out": f.config.out,
            "kind": f.kind,
            "error": f.error,
            "checkpoint_step": f.kept_step,
        }
        for f in failures
    ]
    with open(os.path.join(root, "sweep.json"), "w", encoding="utf-8") as f:
        json.dump(
            {
                "runs": [{"config": s["config"], "model": s["model"], "aggregate": s["aggregate"]} for s in done],
                "failed": failed,
                "table": table,
            },
            f,
            indent=2,
            default=float,
        )
    with open(os.path.join(root, "sweep.md"), "w", encoding="utf-8") as f:
        f.write(table + "\n")
        for failure in failures:
            f.write(f"\nfailed: {failure}\n")


def run_sweep(
    configs: Sequence[TrainConfig],
    backend: str = "ray",
    address: str | None = None,
    num_cpus: int | None = None,
    *,
    resume: bool = False,
    retries: int = 3,
    retry_exceptions: bool = False,
    timeout: float | Sequence[float] | None = None,
) -> list[dict[str, Any]]:
    """Runs a sweep's configs — ``"ray"``: as Ray tasks (:func:`ray_sweep`), ``"local"``: one after another
    here (:func:`_local_run`) — and writes ``sweep.json`` / ``sweep.md`` (:func:`write_sweep`) in the folder above
    the runs', from every finished run. Returns the runs' summaries in the order of ``configs``.

    Args:
        configs: the runs (:func:`sweep_configs`).
        backend, address, num_cpus: where they run.
        resume: skip the runs whose folders hold them complete and valid (:func:`finished_run`; checked before
            anything runs) and continue the others from their checkpoints, if they have any.
        retries: reruns of a run whose worker died (Ray's ``max_retries``; locally: a dead vector-env worker).
        retry_exceptions: also rerun a run that raised (up to ``retries`` times).
        timeout: ``"ray"``: seconds a run may take (one number, or one per config; ``None``: no limit).

    Raises:
        SweepFailures: some runs did not finish (after every run ended, and the sweep's files are written).
        RunFileError: with ``resume``, a run folder that fails its checks or holds other settings.
        ResourceError: a run asks for more CPUs than the Ray cluster has (before anything is made).
    """
    if backend not in ("ray", "local"):
        raise ValueError("backend must be 'ray' or 'local'")
    if backend == "local" and timeout is not None:
        raise ValueError("a timeout needs the ray backend: a run in this process cannot be abandoned")
    hook = read_hook()
    root = _sweep_root(configs)
    summaries: list[dict[str, Any] | None] = [finished_run(c) if resume else None for c in configs]
    todo = [k for k, s in enumerate(summaries) if s is None]
    if resume:
        print(
            f"resuming: {len(configs) - len(todo)} of {len(configs)} runs already complete in {root}",
            file=sys.stderr,
            flush=True,
        )
    failures: list[RunFailure] = []
    if backend == "ray" and todo:
        limits = timeout if timeout is None or isinstance(timeout, (int, float)) else [timeout[k] for k in todo]
        found: list[RunFailure] = []
        done = ray_sweep(
            [configs[k] for k in todo],
            address=address,
            num_cpus=num_cpus,
            resume=resume,
            on_done=lambda c: print(f"done: {c.out}", flush=True),
            retries=retries,
            retry_exceptions=retry_exceptions,
            timeout=limits,
            hook=hook,
            failures=found,
        )
        for i, k in enumerate(todo):
            summaries[k] = done[i]
        failures = [replace(f, index=todo[f.index]) for f in found]
    elif backend == "local":
        for k in todo:
            summaries[k], failure = _local_run(k, configs[k], resume, retries, retry_exceptions, hook)
            if failure is not None:
                failures.append(failure)
    os.makedirs(root, exist_ok=True)
    write_sweep(root, summaries, failures)
    if failures:
        raise SweepFailures(summaries, failures, root)
    return summaries  # type: ignore[return-value]  (every run finished)


__all__ = [
    "SWEPT",
    "RunFailure",
    "SweepFailures",
    "default_timeout",
    "finished_run",
    "ray_sweep",
    "run_name",
    "run_sweep",
    "sweep_configs",
    "sweep_table",
    "write_sweep",
]
