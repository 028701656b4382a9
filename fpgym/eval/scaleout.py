"""Ray Core as the scale-out engine (extra ``ray``): start-up and a generic ordered map over Ray tasks.

What runs in the tasks lives with what it is about: evaluation episodes in :mod:`fpgym.eval.runner`, training
runs in :mod:`fpgym.learn.rl_training`; both call :func:`ray_map`. Every task builds its env inside its worker (the ids
are registered per process: the task imports :mod:`fpgym` there), so a worker needs fpgym installed — on one
machine it is; on a cluster install it on every node (see the README). Results travel back through Ray's object
store, so no shared filesystem is needed.

Plain Ray Core (``ray.remote`` / ``ray.get``), not RLlib: RLlib pins an older gymnasium and is not needed to
fan out independent jobs. Imported only when a Ray backend is asked for (``import fpgym`` never imports ray).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from fpgym.policies.saved_run import TORCH_THREADS_ENV

FORWARDED_ENV: tuple[str, ...] = (TORCH_THREADS_ENV,)
"""Environment variables of this process that every task sees too (set in its ``runtime_env``): a worker of a local
instance inherits the environment the instance was started with, not what changed after, and a cluster's workers
inherit nothing of it — torch's threads for a saved policy
(:data:`fpgym.policies.saved_run.TORCH_THREADS_ENV`, set by ``evaluate.py --torch-threads``)."""


def forwarded_env() -> dict[str, str]:
    """The variables of :data:`FORWARDED_ENV` this process has set, by name."""
    return {name: os.environ[name] for name in FORWARDED_ENV if name in os.environ}


def _ray() -> Any:
    """The ``ray`` module (:class:`fpgym.extras.MissingExtraError` naming the extra if it is not installed)."""
    from fpgym.extras import require

    require("ray", "ray", what="the Ray backend")
    import ray

    return ray


def init(address: str | None = None, num_cpus: int | None = None) -> Any:
    """Connects to Ray, once per process, and returns the ``ray`` module.

    Args:
        address: a cluster (``"auto"``, ``"ray://head:10001"``, ``"head:6379"``). ``None``: ``$RAY_ADDRESS`` if it
            is set (as inside ``ray job submit``), else a new local instance.
        num_cpus: CPUs of a new local instance (default: all of this machine's); ignored when connecting.

    Usage statistics are off unless ``$RAY_USAGE_STATS_ENABLED`` says otherwise; the dashboard is not started
    for a local instance.
    """
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    ray = _ray()
    if ray.is_initialized():
        return ray
    if address is None and not os.environ.get("RAY_ADDRESS"):
        ray.init(num_cpus=num_cpus, include_dashboard=False)
    else:
        ray.init(address=address)
    return ray


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def describe_error(exc: BaseException) -> str:
    """A task's error in one line: ``Type: message`` of the exception raised inside a task (not Ray's wrapper and
    its remote traceback), or of Ray's own error (a worker that died, a cancelled task, ...)."""
    ray = _ray()
    if isinstance(exc, ray.exceptions.RayTaskError) and getattr(exc, "cause", None) is not None:
        exc = exc.cause
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if isinstance(exc, ray.exceptions.RayError) and not text:
        text = type(exc).__doc__ or ""
    return _one_line(f"{type(exc).__name__}: {text}" if text else type(exc).__name__)


@dataclass(frozen=True)
class TaskFailure:
    """A task that did not return: its index in ``calls``, what happened (``kind``: ``"error"`` — an exception
    in the task, ``"crashed"`` — its worker or node died (after Ray's retries), ``"timeout"`` — cancelled at its
    timeout), the error in one line and the exception Ray raised for it (``None`` for a timeout)."""

    index: int
    kind: str
    error: str
    exception: BaseException | None = field(default=None, compare=False, repr=False)


class ResourceError(ValueError):
    """A task asks for more CPUs than the cluster has (one line), found before anything is submitted."""


def check_resources(num_cpus: int | Sequence[int]) -> None:
    """Refuses (:class:`ResourceError`, one line) a request no node of the cluster :func:`init` connected to can
    meet: a task asking for more CPUs than the cluster's total (``ray.cluster_resources()``) would wait forever.
    An autoscaling cluster that could grow is not foreseen: its current resources count."""
    ray = init()
    cpus = [int(num_cpus)] if isinstance(num_cpus, int) else [int(c) for c in num_cpus]
    if not cpus:
        return
    have = float(ray.cluster_resources().get("CPU", 0.0))
    want = max(cpus)
    if want < 0:
        raise ResourceError(f"a task cannot ask for {want} CPUs")
    if want > have:
        raise ResourceError(
            f"a task asks for {want} CPUs but the Ray cluster has {have:g} in all: it would never "
            "start (ask for fewer CPUs per task, or use a bigger cluster)"
        )


WARM_TIMEOUT_S = 300.0
"""How long :func:`ray_map` waits for the cluster's workers to start and import the task's module [s]."""


def _warm_worker(module: str) -> int:
    """A no-op task that imports ``module`` (the real task's): run on every CPU before tasks with a timeout, so a
    timeout counts the task's own run, not its worker's start (seconds of imports on a loaded machine)."""
    import importlib
    import os

    importlib.import_module(module)
    return os.getpid()


def ray_map(
    fn: Callable[..., Any],
    calls: Sequence[tuple[Any, ...]],
    num_cpus: int | Sequence[int] = 1,
    on_done: Callable[[int], Any] | None = None,
    on_result: Callable[[int, Any], Any] | None = None,
    *,
    retries: int = 3,
    retry_exceptions: bool = False,
    timeout: float | Sequence[float] | None = None,
    failures: list[TaskFailure] | None = None,
) -> list[Any]:
    """``[fn(*call) for call in calls]`` as Ray tasks (on the instance :func:`init` connected to), results in the
    order of ``calls`` whatever order they finish in.

    Every task runs to its own end: one that fails does not stop the others. At most as many tasks are in
    flight as the cluster has CPUs for (so a task starts when it is submitted and its timeout counts its own
    run, not its wait in a queue).

    Args:
        fn: a picklable function (module-level).
        calls: its arguments, one tuple per task (ObjectRefs among them are resolved by Ray).
        num_cpus: CPUs each task asks for (one number, or one per call); more than the cluster has in all:
            :class:`ResourceError` before anything is submitted.
        on_done: called with a call's index when it finishes, or fails (e.g. a progress bar).
        on_result: called with a call's index and result when it finishes (e.g. to write its files at once).
        retries: how often Ray reruns a task whose worker process (or node) died (Ray's ``max_retries``).
        retry_exceptions: also rerun a task that raised (up to ``retries`` times); off by default, since an
            exception of a deterministic task repeats.
        timeout: seconds a task may run (one number, or one per call; ``None``: no limit); a task past it is
            cancelled (``ray.cancel(force=True)``: its worker is killed) and fails as ``"timeout"``.
        failures: the tasks that did not return are appended here (:class:`TaskFailure`), their results left
            ``None``. Without it, the first failure's exception is raised once every task has ended (a task's
            own exception as Ray raises it: an instance of its type too).
    """
    import time

    ray = init()
    n = len(calls)
    cpus = [int(num_cpus)] * n if isinstance(num_cpus, int) else [int(c) for c in num_cpus]
    limits = [timeout] * n if timeout is None or isinstance(timeout, (int, float)) else list(timeout)
    if len(cpus) != n or len(limits) != n:
        raise ValueError(f"{n} calls but {len(cpus)} CPU counts and {len(limits)} timeouts")
    check_resources(cpus)
    options: dict[str, Any] = {"max_retries": int(retries), "retry_exceptions": bool(retry_exceptions)}
    env_vars = forwarded_env()
    if env_vars:  # merged into the job's own runtime_env (a task's env_vars win over the job's)
        options["runtime_env"] = {"env_vars": env_vars}
    remote = {c: ray.remote(num_cpus=c, **options)(fn) for c in set(cpus)}
    total = float(ray.cluster_resources().get("CPU", 1.0))
    if any(limit is not None for limit in limits):  # workers started before any deadline runs: a timeout counts
        warm = ray.remote(num_cpus=1, **{k: v for k, v in options.items() if k == "runtime_env"})(_warm_worker)
        ray.get([warm.remote(fn.__module__) for _ in range(max(1, int(total)))], timeout=WARM_TIMEOUT_S)
    results: list[Any] = [None] * n
    errors: list[tuple[int, BaseException | None, TaskFailure]] = []
    waiting = list(range(n))
    running: dict[Any, tuple[int, float]] = {}  # ref -> (index, deadline)
    in_use = 0.0

    def fail(k: int, kind: str, error: str, exc: BaseException | None) -> None:
        errors.append((k, exc, TaskFailure(k, kind, error, exc)))
        if on_done is not None:
            on_done(k)

    while waiting or running:
        while waiting and (not running or in_use + max(cpus[waiting[0]], 0) <= total):
            k = waiting.pop(0)
            limit = limits[k]
            running[remote[cpus[k]].remote(*calls[k])] = (k, math.inf if limit is None else time.monotonic() + limit)
            in_use += max(cpus[k], 0)
        soonest = min(deadline for _, deadline in running.values())
        wait_s = None if soonest == math.inf else max(0.0, min(soonest - time.monotonic(), 1.0))
        done, _ = ray.wait(list(running), num_returns=1, timeout=wait_s)
        for ref in done:
            k, _ = running.pop(ref)
            in_use -= max(cpus[k], 0)
            try:
                results[k] = ray.get(ref)
            except ray.exceptions.TaskCancelledError as exc:  # pragma: no cover - cancelled by someone else
                fail(k, "timeout", describe_error(exc), exc)
                continue
            except ray.exceptions.RayTaskError as exc:
                fail(k, "error", describe_error(exc), exc)
                continue
            except ray.exceptions.RayError as exc:  # the worker or its node died (after Ray's retries)
                fail(k, "crashed", f"{describe_error(exc)} (after {int(retries)} retries)", exc)
                continue
            if on_result is not None:
                on_result(k, results[k])
            if on_done is not None:
                on_done(k)
        now = time.monotonic()
        for ref, (k, deadline) in list(running.items()):
            if now >= deadline:
                ray.cancel(ref, force=True)
                running.pop(ref)
                in_use -= max(cpus[k], 0)
                fail(k, "timeout", f"timed out after {limits[k]:g} s (cancelled)", None)
    errors.sort(key=lambda e: e[0])
    if failures is not None:
        failures.extend(f for _, _, f in errors)
    elif errors:
        _, exc, failure = errors[0]
        raise exc if exc is not None else TimeoutError(f"task {failure.index}: {failure.error}")
    return results


__all__ = [
    "FORWARDED_ENV",
    "forwarded_env",
    "ResourceError",
    "TaskFailure",
    "check_resources",
    "describe_error",
    "init",
    "ray_map",
]
