"""Run policies on fpgym envs and tabulate their scorecards (the logic behind ``baselines/evaluate.py``).

Episodes run here, in a local process pool, or as Ray tasks (:func:`run_jobs`, ``backend="ray"``: the episode
task is defined here, Ray's start-up and the map over tasks are :mod:`fpgym.eval.scaleout`'s). Failures are per
job (:class:`JobFailures`, :class:`JobFailure`): a job that raises, whose worker dies or that overruns its timeout
is named, and the other jobs run on (docs/scaleout.md).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from fpgym.eval.job_hook import call_hook, read_hook
from fpgym.policies.registry import (  # noqa: F401  (make_policy, supports, why_not: the runner's API too)
    CLI_NAMES,
    interface_kind,
    lookup,
    make_policy,
    policy_env_kwargs,
    supports,
    why_not,
)
from fpgym.randomization import LEVELS as RANDOMIZATION_LEVELS
from fpgym.wrappers.scorecard import SCORECARD_KEYS, Scorecard

Policy = Callable[[np.ndarray], np.ndarray]
POLICIES: tuple[str, ...] = CLI_NAMES
"""The policy names ``baselines/evaluate.py --policy`` offers (:data:`fpgym.policies.registry.CLI_NAMES`)."""


def load_sb3_policy(source: str | bytes, trust: bool = False) -> Policy:
    """A policy from a stable-baselines3 model — a ``.zip`` path or its bytes — with its run files if it has them
    (:class:`fpgym.policies.saved_run.RunPolicy`; deterministic actions). Bytes are loaded from memory: no
    temporary file. A plain SB3 zip (bytes, or a path without ``run.json``) loads only with ``trust``."""
    from fpgym.policies.saved_run import MODEL_FILE, RunPolicy, pack

    if isinstance(source, bytes):
        return RunPolicy({MODEL_FILE: source}, "these bytes", trust)
    return RunPolicy(pack(source), source, trust)


def _numeric(value: Any) -> bool:
    if isinstance(value, (bool, np.bool_)):
        return True
    if isinstance(value, (int, float, np.floating, np.integer)):
        return True
    return isinstance(value, np.ndarray) and value.dtype.kind in "fiub"


def rollout(
    env_id: str,
    policy: str | Policy,
    seed: int,
    env_kwargs: dict[str, Any] | None = None,
    trace: bool = False,
    recording: Any = None,
    model: dict[str, bytes] | None = None,
    label: str | None = None,
    trust: bool = False,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """One episode with a named policy, or a policy given as a callable ``obs → action`` (named ``label`` in the
    row), logged to the Rerun ``recording`` if one is given. A policy with a ``check(env)`` method (a saved model,
    a BC policy) is asked first whether it fits the env. ``trust``: a saved model that loads only by unpickling
    is loaded (:func:`fpgym.policies.registry.make_policy`).

    Returns:
        ``(row, traces)``: the scorecard plus ``env``, ``policy``, ``seed``, ``return``; and, with ``trace``, every
        numeric per-step ``info`` signal of the env (its task's and its robot interface's) as an array, the phase
        names (``phase``), and each named part of the observation (``obs/<name>``, from
        ``env.unwrapped.obs_layout``) — empty otherwise.
    """
    policy_name = policy if isinstance(policy, str) else (label or "policy")
    run: Any = None
    if isinstance(policy, str) and lookup(policy).pack is not None:  # a saved run: in the wrappers it was trained in
        from fpgym.eval.run_env import make_run_env

        run = make_policy(policy, None, seed, model, trust=trust)
    if run is not None and run.spec is not None:
        if run.spec.env != env_id:
            raise ValueError(f"{policy} was trained on {run.spec.env}, not {env_id}")
        env: gym.Env = make_run_env(run.spec, {"randomize": "none", **(env_kwargs or {})})  # not its training level
    else:
        kwargs = policy_env_kwargs(policy, env_id, env_kwargs) if isinstance(policy, str) else (env_kwargs or {})
        env = Scorecard(gym.make(env_id, **kwargs))
    if recording is not None:
        from fpgym.wrappers.rerun_recorder import RerunRecorder

        env = RerunRecorder(env, recording=recording, prefix=f"{env_id}/{policy_name}/seed{seed}")
    if run is not None:
        act: Policy = run
    elif isinstance(policy, str):
        act = make_policy(policy, env, seed)
    else:
        act = policy
    check = getattr(act, "check", None)
    if check is not None:
        check(env)
    obs, _ = env.reset(seed=seed)
    total = 0.0
    steps: list[dict[str, Any]] = []
    observations = [obs]
    while True:
        obs, reward, terminated, truncated, info = env.step(act(obs))
        total += float(reward)
        if trace:
            steps.append(info)
            observations.append(obs)
        if terminated or truncated:
            break
    layout = env.unwrapped.obs_layout
    env.close()
    traces: dict[str, np.ndarray] = {}
    if trace:
        keys = [k for k, v in steps[0].items() if _numeric(v) and all(k in s for s in steps)]
        traces = {k: np.array([s[k] for s in steps]) for k in keys}
        traces["phase"] = np.array([s["phase"] for s in steps])  # the task's phase names (plots mark them)
        obs_arr = np.array(observations[1:])
        traces.update({f"obs/{name}": obs_arr[:, part] for name, part in layout.items()})
    row = {"env": env_id, "policy": policy_name, "seed": seed, "return": total, **info["scorecard"]}
    return row, traces


def run_episode(
    env_id: str, policy: str, seed: int, env_kwargs: dict[str, Any] | None = None, recording: Any = None
) -> dict[str, Any]:
    """One episode; returns its scorecard plus ``env``, ``policy``, ``seed`` and ``return``."""
    return rollout(env_id, policy, seed, env_kwargs, recording=recording)[0]


Job = tuple[str, str, int] | tuple[str, str, int, str]
"""An episode: ``(env_id, policy, seed)`` or ``(env_id, policy, seed, randomize)`` (a randomisation level of
:mod:`fpgym.randomization`; default: the ``randomize`` of the shared env kwargs, else ``"none"``)."""

LEVELS = RANDOMIZATION_LEVELS
"""Every level name (an env takes its scheme's: :func:`fpgym.registration.levels_of`)."""


def job_kwargs(job: Job, env_kwargs: dict[str, Any] | None) -> tuple[str, str, int, dict[str, Any]]:
    """``(env_id, policy, seed, kwargs)`` of a job: the shared env kwargs with the job's randomisation level."""
    env_id, policy, seed = job[:3]
    kwargs = dict(env_kwargs or {})
    if len(job) > 3:
        level = job[3]  # type: ignore[misc]
        if level not in LEVELS:
            raise ValueError(f"unknown randomisation level {level!r}; choose one of {LEVELS}")
        kwargs["randomize"] = level  # explicit, also "none": a trained run's own level must not leak in
    return env_id, policy, int(seed), kwargs


def run_job(
    job: Job,
    env_kwargs: dict[str, Any] | None = None,
    trace: bool = False,
    recording: Any = None,
    model: dict[str, bytes] | None = None,
    trust: bool = False,
    hook: str | None = None,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """One job (see :data:`Job`) as :func:`rollout` does it; the row also carries its ``randomize`` level.
    ``model``: the bytes of the job's saved model, if it names one (read once by the caller); ``trust``:
    :func:`rollout`'s; ``hook``: the job hook's value (:mod:`fpgym.eval.job_hook`: the tests' faults)."""
    env_id, policy, seed, kwargs = job_kwargs(job, env_kwargs)
    call_hook(hook, seed)
    row, traces = rollout(env_id, policy, seed, kwargs, trace=trace, recording=recording, model=model, trust=trust)
    return {**row, "randomize": kwargs.get("randomize", "none")}, traces


def _ray_episode(
    job: Job,
    env_kwargs: dict[str, Any],
    trace: bool,
    model: dict[str, bytes] | None,
    trust: bool = False,
    hook: str | None = None,
) -> Any:
    """A Ray task: one episode, its env built in the worker (a saved model arrives as its files' bytes, loaded
    as here: :func:`rollout`)."""
    import fpgym  # noqa: F401  (registers the ids in the worker process)

    return run_job(job, env_kwargs, trace, model=model, trust=trust, hook=hook)


def _job(args: tuple[Job, dict[str, Any], bool, bool, str | None]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    job, env_kwargs, trace, trust, hook = args
    return run_job(job, env_kwargs, trace, trust=trust, hook=hook)


def job_name(job: Job, env_kwargs: dict[str, Any] | None = None) -> str:
    """A job in words: ``fpgym/PumaPolish-v0 · expert · seed 3 · randomize none``."""
    env_id, policy, seed, kwargs = job_kwargs(job, env_kwargs)
    return f"{env_id} · {policy} · seed {seed} · randomize {kwargs.get('randomize', 'none')}"


@dataclass(frozen=True)
class JobFailure:
    """A job that returned no row: its index in ``jobs``, the job, what happened (``kind``: ``"error"`` — its
    episode raised; ``"crashed"`` — its worker process died, after the retries; ``"timeout"`` — abandoned at its
    timeout), the error in one line (``Type: message``), the job in words (:func:`job_name`) and the exception
    itself (``None`` for a timeout or a dead local worker)."""

    index: int
    job: Job
    kind: str
    error: str
    name: str = ""
    exception: BaseException | None = field(default=None, compare=False, repr=False)

    def __str__(self) -> str:
        return f"{self.name or self.job}: {self.error}"


class JobFailures(RuntimeError):
    """Raised by :func:`run_jobs` once every job has ended, when some returned no row.

    Attributes:
        results: ``(row, traces)`` per job, in the order of ``jobs``; ``None`` where the job failed.
        failures: the failed jobs (:class:`JobFailure`), in the order of ``jobs``.
    """

    def __init__(self, results: list[Any], failures: list[JobFailure]) -> None:
        self.results, self.failures = results, failures
        super().__init__(f"{len(failures)} of {len(results)} jobs failed; the first: {failures[0]}")


def error_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _check_saved(jobs: Sequence[Job], trust: bool) -> None:
    """A saved policy that cannot load (missing, changed, untrusted): its :class:`RunFileError` before anything
    runs, not one failure per job. Without ``trust`` it is built here (nothing is unpickled)."""
    if trust:
        return
    from fpgym.policies.saved_run import RunPolicy

    for policy in dict.fromkeys(job[1] for job in jobs):
        pack = lookup(policy).pack
        if pack is not None:
            RunPolicy(pack(policy), policy, trust=False)


BACKENDS = ("local", "ray")


class _Progress:
    """Episodes done: a tqdm bar on a terminal; when stderr is not one (piped, a log file), one line per episode
    (at most 50 lines: every ⌈n/50⌉ episodes) with the elapsed time."""

    def __init__(self, total: int) -> None:
        import time

        self.total, self.done, self._clock = total, 0, time.perf_counter
        self._t0 = self._clock()
        self._every = max(1, -(-total // 50))
        self._bar = None
        if sys.stderr.isatty():
            try:
                from tqdm import tqdm

                self._bar = tqdm(total=total, desc="episodes", unit="ep", file=sys.stderr)
            except ImportError:  # pragma: no cover - tqdm comes with the train extra
                self._bar = None

    def update(self, n: int = 1) -> None:
        self.done += n
        if self._bar is not None:
            self._bar.update(n)
        elif self.done % self._every == 0 or self.done == self.total:
            print(f"episodes: {self.done}/{self.total} ({self._clock() - self._t0:.0f} s)", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def run_jobs(
    jobs: Sequence[Job],
    env_kwargs: dict[str, Any] | None = None,
    trace: bool = False,
    recording: Any = None,
    workers: int = 1,
    progress: bool = True,
    backend: str = "local",
    address: str | None = None,
    trust: bool = False,
    *,
    on_result: Callable[[int, tuple[dict[str, Any], dict[str, np.ndarray]]], Any] | None = None,
    retries: int = 3,
    retry_exceptions: bool = False,
    timeout: float | Sequence[float | None] | None = None,
    cpus: int = 1,
) -> list[tuple[dict[str, Any], dict[str, np.ndarray]]]:
    """Runs episodes (see :data:`Job`) and returns ``(row, traces)`` per job, in the order of ``jobs`` whatever
    the backend.

    Failures are per job: a job that raises, whose worker dies (after ``retries`` reruns) or that overruns its
    ``timeout`` does not stop the others. Once every job has ended, :class:`JobFailures` is raised if any failed:
    it carries every finished result (``None`` where a job failed) and a :class:`JobFailure` per failed job,
    naming it and its error in one line. A saved policy that cannot load at all (untrusted, changed) raises its
    :class:`~fpgym.policies.saved_run.RunFileError` before anything runs.

    Args:
        jobs: the episodes.
        env_kwargs: kwargs of every env (a job's level overrides their ``randomize``).
        trace: also return the per-step signals (:func:`rollout`).
        recording: a Rerun recording stream (local backend, one worker).
        workers: ``local``: processes (1: this one). ``ray``: CPUs of the local Ray instance it starts, if it
            starts one (default: all).
        progress: a progress bar (tqdm, if installed) on stderr.
        backend: ``"local"`` (this process or a process pool) or ``"ray"`` (Ray tasks, :mod:`fpgym.eval.scaleout`;
            extra ``ray``).
        address: ``ray``: the cluster to connect to (default: ``$RAY_ADDRESS``, else a local instance).
        trust: load saved models that load only by unpickling (:func:`rollout`; ``evaluate.py --trust``).
        on_result: called in this process with a job's index and ``(row, traces)`` as soon as it finishes (in
            the order they finish), e.g. to write its row at once.
        retries: reruns of a job whose worker process died (Ray: ``max_retries``; the local pool: the jobs in
            flight when a worker died rerun alone in a fresh pool, a death counted against a job running alone).
        retry_exceptions: also rerun a job that raised, up to ``retries`` times (off: an episode is
            deterministic, its exception would repeat).
        timeout: seconds each job may run (one number, or one per job; ``None``: no limit). Ray cancels a job
            past it (``ray.cancel(force=True)``); the local pool kills its workers and reruns the other jobs in
            flight in a fresh pool. ``workers=1``: the jobs then run in one worker process, not this one.
        cpus: CPUs each Ray task asks for; more than the cluster has: a
            :class:`~fpgym.eval.scaleout.ResourceError` (one line) before anything is submitted.

    Raises:
        JobFailures: some jobs failed (after every job ended).
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {BACKENDS}")
    if recording is not None and (backend != "local" or workers > 1 or timeout is not None):
        raise ValueError(
            "a Rerun recording is written in this process: use the local backend with one worker and no timeout"
        )
    if retries < 0:
        raise ValueError(f"retries must be >= 0, got {retries}")
    kwargs = dict(env_kwargs or {})
    for job in jobs:
        job_kwargs(job, kwargs)  # bad levels fail here, before anything runs
    limits = [timeout] * len(jobs) if timeout is None or isinstance(timeout, (int, float)) else list(timeout)
    if len(limits) != len(jobs):
        raise ValueError(f"{len(jobs)} jobs but {len(limits)} timeouts")
    if any(t is not None and not t > 0 for t in limits):
        raise ValueError(f"a timeout must be > 0 s, got {timeout}")
    _check_saved(jobs, trust)

    hook = read_hook()  # shipped with every job: it reaches workers that started before it was set
    bar = _Progress(len(jobs)) if progress else None
    tick = bar.update if bar is not None else (lambda n=1: None)
    results: list[Any] = [None] * len(jobs)
    failures: list[JobFailure] = []

    def done(k: int, result: Any) -> None:
        results[k] = result
        if on_result is not None:
            on_result(k, result)
        tick()

    def failed(k: int, kind: str, error: str, exc: BaseException | None = None) -> None:
        failures.append(JobFailure(k, jobs[k], kind, error, job_name(jobs[k], kwargs), exc))
        tick()

    try:
        if backend == "ray":
            from fpgym.eval import scaleout

            ray = scaleout.init(address, workers if workers > 1 else None)
            scaleout.check_resources(cpus)  # before anything is shipped
            models: dict[str, Any] = {}
            for job in jobs:  # a saved model (with its run files) is read here once, shipped through the object store
                pack = lookup(job[1]).pack
                if pack is not None and job[1] not in models:
                    models[job[1]] = ray.put(pack(job[1]))
            calls = [(job, kwargs, trace, models.get(job[1]), trust, hook) for job in jobs]
            lost: list[scaleout.TaskFailure] = []
            scaleout.ray_map(
                _ray_episode,
                calls,
                num_cpus=cpus,
                on_result=done,
                retries=retries,
                retry_exceptions=retry_exceptions,
                timeout=limits,
                failures=lost,
            )
            for f in lost:
                failed(f.index, f.kind, f.error, f.exception)
        elif workers <= 1 and all(t is None for t in limits):
            for k, job in enumerate(jobs):
                for _attempt in range(retries + 1 if retry_exceptions else 1):
                    try:
                        result = run_job(job, kwargs, trace, recording, trust=trust, hook=hook)
                    except Exception as exc:  # noqa: BLE001 - every job's outcome is collected
                        error = exc
                        continue
                    done(k, result)
                    break
                else:
                    failed(k, "error", error_line(error), error)
        else:
            _pool_jobs(
                jobs, kwargs, trace, trust, hook, max(1, workers), limits, retries, retry_exceptions, done, failed
            )
    finally:
        if bar is not None:
            bar.close()
    if failures:
        failures.sort(key=lambda f: f.index)
        raise JobFailures(results, failures) from failures[0].exception
    return results


def _pool_jobs(
    jobs: Sequence[Job],
    kwargs: dict[str, Any],
    trace: bool,
    trust: bool,
    hook: str | None,
    workers: int,
    limits: list[float | None],
    retries: int,
    retry_exceptions: bool,
    done: Callable[[int, Any], Any],
    failed: Callable[..., Any],
) -> None:
    """The jobs in a local process pool, at most ``workers`` in flight (so that a job's timeout counts its own
    run); a job past its timeout, or a worker that died, ends the pool (its processes killed) and the other jobs
    in flight rerun in a fresh one. A pool does not say whose worker died: the jobs then in flight are suspects,
    each rerun alone, and a death while one runs alone counts against it (failed once more than ``retries``)."""
    import time
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    waiting = list(range(len(jobs)))
    crashes = [0] * len(jobs)
    raised = [0] * len(jobs)
    suspects: set[int] = set()
    while waiting:
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=_pool_context(), initializer=_exit_with_parent)
        warmed, _ = wait([pool.submit(_warm) for _ in range(workers)])  # started before any deadline runs
        if any(f.exception() is not None for f in warmed):  # a worker that cannot start: the jobs meet it as before
            pool.shutdown(wait=False, cancel_futures=True)
            pool = ProcessPoolExecutor(max_workers=workers, mp_context=_pool_context(), initializer=_exit_with_parent)
        running: dict[Any, tuple[int, float]] = {}
        broken = broken_by_crash = False
        try:
            while (waiting or running) and not broken:
                while waiting and len(running) < workers:
                    alone = waiting[0] in suspects  # a job in flight when a worker died runs alone: blamed exactly
                    if running and (alone or any(j in suspects for j, _ in running.values())):
                        break
                    k = waiting.pop(0)
                    deadline = math.inf if limits[k] is None else time.monotonic() + float(limits[k])  # type: ignore
                    running[pool.submit(_job, (jobs[k], kwargs, trace, trust, hook))] = (k, deadline)
                soonest = min(d for _, d in running.values())
                finished, _ = wait(
                    list(running),
                    timeout=None if soonest == math.inf else max(0.0, soonest - time.monotonic()),
                    return_when=FIRST_COMPLETED,
                )
                flight = len(running)
                for future in finished:
                    k, _ = running.pop(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        if k not in suspects and flight > 1:
                            suspects.add(k)  # with others in flight: not known whose worker died
                            waiting.insert(0, k)
                            broken = broken_by_crash = True
                            continue
                        suspects.add(k)
                        broken_by_crash = True
                        crashes[k] += 1
                        if crashes[k] > retries:
                            failed(k, "crashed", f"a worker process died (after {retries} retries)")
                        else:
                            waiting.insert(0, k)
                        broken = True
                    except Exception as exc:  # noqa: BLE001 - every job's outcome is collected
                        raised[k] += 1
                        if retry_exceptions and raised[k] <= retries:
                            waiting.insert(0, k)
                        else:
                            failed(k, "error", error_line(exc), exc)
                    else:
                        done(k, result)
                now = time.monotonic()
                for future, (k, deadline) in list(running.items()):
                    if now >= deadline:
                        running.pop(future)
                        failed(k, "timeout", f"timed out after {limits[k]:g} s (abandoned, its worker killed)")
                        broken = True
            for k, _ in running.values():  # in flight beside a stuck or dead worker: rerun in a fresh pool
                waiting.insert(0, k)
                if broken_by_crash:
                    suspects.add(k)
            waiting.sort()
        finally:
            if broken:
                for process in list(getattr(pool, "_processes", {}).values()):
                    process.kill()
            pool.shutdown(wait=not broken, cancel_futures=True)


PARENT_POLL_S = 1.0
"""How often a local worker looks whether the process that started it is still there [s] (where the system cannot
tell it, :func:`_exit_with_parent`)."""


def _exit_with_parent() -> None:
    """A local worker's start: it ends when the process that started it dies, ``kill -9`` included. A killed
    driver's workers were left running, holding their memory: a pool's workers wait on its queue for ever.

    On Linux the kernel sends the worker SIGKILL when its parent dies (``prctl(PR_SET_PDEATHSIG)``). Elsewhere,
    and as a second guard, a daemon thread ends the worker once its parent changes (it is adopted by another)."""
    import signal
    import threading
    import time

    parent = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL))  # 1 = PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # no prctl here: the thread below
            pass
    if os.getppid() != parent:  # died before the guard was set
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL_S)
        os._exit(1)

    threading.Thread(target=watch, name="fpgym-parent-watch", daemon=True).start()


def _warm() -> int:
    """A no-op job: a new pool's workers run it before the real jobs, so that a job's timeout counts its episode,
    not its worker's start (a fork server's child imports fpgym first: seconds on a loaded machine)."""
    return os.getpid()


def _pool_context() -> Any:
    """The local workers' start method: forked (fast) — unless Ray runs in this process: a process forked beside
    Ray's threads inherits their locks mid-use and can crash (seen: a segmentation fault in a forked worker after a
    Ray cluster was started in the same test session), so then from a fresh fork server, which imports this
    module once for all its children."""
    import multiprocessing

    ray = sys.modules.get("ray")
    if ray is not None and getattr(ray, "is_initialized", lambda: False)():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload([__name__])
        return context
    return None


def aggregate(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (env, policy, randomisation level): the mean and the worst (max; min for ``success`` and
    ``return``) of every scorecard key, in the order the groups first appear."""
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["env"], row["policy"], row.get("randomize", "none")), []).append(row)
    out = []
    for (env_id, policy, level), group in groups.items():
        agg: dict[str, Any] = {"env": env_id, "policy": policy, "randomize": level, "episodes": len(group)}
        for key in ("return", *SCORECARD_KEYS):
            values = np.array([float(r[key]) for r in group])
            if np.isnan(values).all():
                agg[f"{key}_mean"] = agg[f"{key}_worst"] = math.nan
                continue
            agg[f"{key}_mean"] = float(np.nanmean(values))
            worst = np.nanmin(values) if key in ("success", "return") else np.nanmax(values)
            agg[f"{key}_worst"] = float(worst)
        out.append(agg)
    return out


TABLE_KEYS = (
    ("pos_err_max_m", "e1 max [m]"),
    ("pos_err_rms_m", "e1 RMS [m]"),
    ("pos_err_free_max_m", "e2 max [m]"),
    ("force_err_max_n", "e3 max [N]"),
    ("force_err_rms_n", "e3 RMS [N]"),
    ("joint_err_max_deg", "joint max [deg]"),
    ("torque_err_max_nm", "torque max [N·m]"),
    ("contact_loss_s", "contact lost [s]"),
    ("success", "success"),
)


def markdown_table(aggregated: Sequence[dict[str, Any]]) -> str:
    """Markdown table: one row per (env, policy[, randomisation level]), each cell ``mean (worst)``; the level
    column appears when some group is randomised."""
    levels = any(row.get("randomize", "none") != "none" for row in aggregated)
    head = "| env | policy | " + ("randomize | " if levels else "") + "episodes | "
    head += " | ".join(label for _, label in TABLE_KEYS) + " |"
    lines = [head, "|" + "---|" * (3 + levels + len(TABLE_KEYS))]
    for row in aggregated:
        cells = []
        for key, _ in TABLE_KEYS:
            mean, worst = row[f"{key}_mean"], row[f"{key}_worst"]
            cells.append("–" if math.isnan(mean) else f"{mean:.3g} ({worst:.3g})")
        level = f"{row.get('randomize', 'none')} | " if levels else ""
        lines.append(f"| {row['env']} | {row['policy']} | {level}{row['episodes']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
