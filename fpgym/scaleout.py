"""Ray Core as the scale-out engine (extra ``ray``): evaluation episodes and training runs as Ray tasks.

Every task builds its env inside its worker (the ids are registered per process: the task imports
:mod:`fpgym` there), so a worker needs fpgym installed — on one machine it is; on a cluster install it on every
node (see the README). Results travel back through Ray's object store: episode rows, and for training runs
every file of the run (``model.zip``, checkpoints, scorecards), which the driver writes under its own output
folder, so no shared filesystem is needed.

Plain Ray Core (``ray.remote`` / ``ray.get``), not RLlib: RLlib pins an older gymnasium and is not needed to
fan out independent jobs. Imported only when a Ray backend is asked for (``import fpgym`` never imports ray).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from fpgym.evaluation import Job, run_job

Result = tuple[dict[str, Any], dict[str, np.ndarray]]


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


def _episode(job: Job, env_kwargs: dict[str, Any], trace: bool, model: bytes | None) -> Result:
    """A Ray task: one episode, its env built in this worker (a saved model arrives as bytes)."""
    import fpgym  # noqa: F401  (registers the ids in this worker process)

    if model is not None:
        path = os.path.join(tempfile.gettempdir(), f"fpgym-{hashlib.sha256(model).hexdigest()[:16]}.zip")
        if not os.path.exists(path):
            with open(path + ".part", "wb") as f:
                f.write(model)
            os.replace(path + ".part", path)
        row, traces = run_job((job[0], path, *job[2:]), env_kwargs, trace)  # type: ignore[arg-type]
        return {**row, "policy": job[1]}, traces
    return run_job(job, env_kwargs, trace)


def run_jobs_ray(
    jobs: Sequence[Job],
    env_kwargs: dict[str, Any] | None = None,
    trace: bool = False,
    address: str | None = None,
    num_cpus: int | None = None,
    on_done: Callable[[], Any] | None = None,
) -> list[Result]:
    """:func:`fpgym.evaluation.run_jobs` on Ray: one task (one CPU) per episode; the same rows, in the order of
    ``jobs``. A saved SB3 model (a policy ending in ``.zip``) is read here once and shipped to the workers.

    Args:
        jobs: the episodes (:data:`fpgym.evaluation.Job`).
        env_kwargs: kwargs of every env.
        trace: also return the per-step signals.
        address, num_cpus: where to run (:func:`init`).
        on_done: called once per finished episode (a progress bar).
    """
    ray = init(address, num_cpus)
    task = ray.remote(num_cpus=1)(_episode)
    models: dict[str, Any] = {}
    for job in jobs:
        if job[1].endswith(".zip") and job[1] not in models:
            with open(job[1], "rb") as f:
                models[job[1]] = ray.put(f.read())
    kwargs = dict(env_kwargs or {})
    refs = [task.remote(job, kwargs, trace, models.get(job[1])) for job in jobs]
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        if on_done is not None:
            for _ in done:
                on_done()
    return ray.get(refs)


# ------------------------------------------------------------------------------------------------ training sweeps
def _train_task(config: dict[str, Any]) -> dict[str, Any]:
    """A Ray task: one training run in a scratch folder of its worker; returns its summary and every file of
    the run (path relative to the run's folder → bytes)."""
    import fpgym  # noqa: F401  (registers the ids in this worker process)
    from fpgym.training import TrainConfig, train

    with tempfile.TemporaryDirectory(prefix="fpgym-run-") as scratch:
        cfg = TrainConfig(**{**config, "out": scratch, "progress_bar": False})
        summary = train(cfg)
        files = {}
        for root, _, names in os.walk(scratch):
            for name in names:
                full = os.path.join(root, name)
                with open(full, "rb") as f:
                    files[os.path.relpath(full, scratch)] = f.read()
    return {"summary": summary, "files": files}


def run_sweep(
    configs: Sequence[Any],
    address: str | None = None,
    num_cpus: int | None = None,
    on_done: Callable[[Any], Any] | None = None,
) -> list[dict[str, Any]]:
    """Independent training runs (:class:`fpgym.training.TrainConfig`) as Ray tasks, each asking for
    ``n_envs`` CPUs; every run's files land in its own ``cfg.out`` on this machine. Returns the runs'
    summaries (``scorecards.json``'s content, ``model`` pointing at the local copy), in the order of ``configs``.

    Args:
        configs: one per run; their ``out`` folders must differ.
        address, num_cpus: where to run (:func:`init`).
        on_done: called with each run's config when its files are written.
    """
    from dataclasses import asdict

    outs = [os.path.abspath(c.out) for c in configs]
    if len(set(outs)) != len(outs):
        raise ValueError("every run of a sweep needs its own output folder")
    ray = init(address, num_cpus)
    refs = [ray.remote(num_cpus=max(int(c.n_envs), 1))(_train_task).remote(asdict(c)) for c in configs]
    index = {ref: k for k, ref in enumerate(refs)}
    summaries: list[dict[str, Any] | None] = [None] * len(refs)
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        for ref in done:
            k = index[ref]
            result = ray.get(ref)
            out = configs[k].out
            for rel, content in result["files"].items():
                path = os.path.join(out, rel)
                os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
                with open(path, "wb") as f:
                    f.write(content)
            summary = result["summary"]
            summary["model"] = os.path.join(out, "model.zip")
            summary["config"]["out"] = out
            with open(os.path.join(out, "scorecards.json"), "w", encoding="utf-8") as f:
                json.dump(summary, f, indent=2, default=float)  # with this machine's paths
            summaries[k] = summary
            if on_done is not None:
                on_done(configs[k])
    return [s for s in summaries if s is not None]


__all__ = ["init", "run_jobs_ray", "run_sweep"]
