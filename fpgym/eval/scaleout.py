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

import os
from collections.abc import Callable, Sequence
from typing import Any


def _ray() -> Any:
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError("the Ray backend needs the 'ray' extra: pip install 'fpgym[ray]'") from exc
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


def ray_map(fn: Callable[..., Any], calls: Sequence[tuple[Any, ...]], num_cpus: int | Sequence[int] = 1,
            on_done: Callable[[int], Any] | None = None, on_result: Callable[[int, Any], Any] | None = None) -> list[Any]:
    """``[fn(*call) for call in calls]`` as Ray tasks (on the instance :func:`init` connected to), results in the
    order of ``calls`` whatever order they finish in.

    Args:
        fn: a picklable function (module-level).
        calls: its arguments, one tuple per task (ObjectRefs among them are resolved by Ray).
        num_cpus: CPUs each task asks for (one number, or one per call).
        on_done: called with a call's index when it finishes (e.g. a progress bar).
        on_result: called with a call's index and result when it finishes (e.g. to write its files at once).
    """
    ray = init()
    cpus = [int(num_cpus)] * len(calls) if isinstance(num_cpus, int) else [int(c) for c in num_cpus]
    remote = {c: ray.remote(num_cpus=c)(fn) for c in set(cpus)}
    refs = [remote[c].remote(*call) for c, call in zip(cpus, calls)]
    index = {ref: k for k, ref in enumerate(refs)}
    results: list[Any] = [None] * len(refs)
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        for ref in done:
            k = index[ref]
            results[k] = ray.get(ref)
            if on_result is not None:
                on_result(k, results[k])
            if on_done is not None:
                on_done(k)
    return results


__all__ = ["init", "ray_map"]
