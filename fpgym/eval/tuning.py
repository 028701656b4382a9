"""Tuning the PUMA expert's force loop on the wrist sensor or the momentum observer: episodes of candidate gains and
their scores (the logic behind ``baselines/tune_wrist.py``, ``baselines/tune_wrist_integral.py`` and
``baselines/tune_observer.py``; docs/torque_split.md, "With a wrist sensor", and docs/observer.md).

A candidate is a dict of the torque-split expert's force-loop options (``force_ki`` [1/s], ``force_kp`` [-],
``contact_gate_n`` [N], ``force_integral_max_ns`` [N·s]), run with ``force_feedback="wrist"`` on an env built with
``wrist_sensor=True`` (or with ``force_feedback="observer"`` and the observer's options, sensorless), on the tuning
seeds :data:`TUNE_SEEDS` only: neither the protocol's evaluation seeds nor its validation seeds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

TUNE_SEEDS: tuple[int, ...] = tuple(range(50_000, 50_006))
"""The tuning episodes' seeds: not the protocol's evaluation seeds, not its validation seeds."""
PLAIN: dict[str, float] = {
    "force_ki": 20.0,
    "force_kp": 0.0,
    "contact_gate_n": -math.inf,
    "force_integral_max_ns": math.inf,
}
"""The straightforward integral loop on the wrist reading: the sensorless expert's gain, no gating, no limit."""


def episode(
    env_id: str,
    seed: int,
    options: dict[str, Any],
    level: str = "train",
    feedback: str | None = "wrist",
    **env_kwargs: Any,
) -> dict[str, float]:
    """One episode of the env's expert with ``options``; its e3 RMS, e3 max [N] and success (a diverged episode:
    e3 RMS and max infinite).

    Args:
        env_id: the id; options: :func:`fpgym.make_expert`'s options; level: the randomisation level.
        feedback: the PUMA force loop's ``force_feedback`` (``"wrist"``: on an env built with the wrist sensor;
            ``"observer"``, ``"estimate"``: sensorless); ``None``: none passed (the IRB140's expert).
        **env_kwargs: more ``gym.make`` kwargs (e.g. a workpiece stiffness).
    """
    import gymnasium as gym

    import fpgym
    from fpgym.wrappers.scorecard import Scorecard

    sensor = {"wrist_sensor": True} if feedback == "wrist" else {}
    env = Scorecard(gym.make(env_id, randomize=level, **sensor, **env_kwargs))
    policy = fpgym.make_expert(env, **({} if feedback is None else {"force_feedback": feedback}), **options)
    obs, _ = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            break
    card = info["scorecard"]
    env.close()
    rms, peak = float(card["force_err_rms_n"]), float(card["force_err_max_n"])
    return {
        "rms": rms if math.isfinite(rms) else math.inf,
        "max": peak if math.isfinite(peak) else math.inf,
        "success": float(card["success"]),
    }


def _job(
    args: tuple[int, str, int, dict[str, Any], str, str | None, dict[str, Any]],
) -> tuple[int, str, dict[str, float]]:
    k, env_id, seed, options, level, feedback, env_kwargs = args
    return k, env_id, episode(env_id, seed, options, level, feedback, **env_kwargs)


def evaluate(
    candidates: list[dict[str, Any]],
    seeds: Sequence[int],
    workers: int,
    ids: Sequence[str],
    level: str = "train",
    feedback: str | None = "wrist",
    **env_kwargs: Any,
) -> list[dict[str, Any]]:
    """Per candidate and id: the mean e3 RMS, e3 max and success over ``seeds`` at ``level``, the force loop on
    ``feedback``, the env built with ``env_kwargs`` (:func:`episode`); ``workers`` ≤ 1 runs in this process."""
    jobs = [
        (k, env_id, seed, c, level, feedback, env_kwargs)
        for k, c in enumerate(candidates)
        for env_id in ids
        for seed in seeds
    ]
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            rows = list(pool.map(_job, jobs, chunksize=4))
    else:
        rows = [_job(j) for j in jobs]
    acc: dict[tuple[int, str], list[dict[str, float]]] = {}
    for k, env_id, row in rows:
        acc.setdefault((k, env_id), []).append(row)
    out = []
    for k, c in enumerate(candidates):
        per_id = {
            env_id: {m: float(np.mean([r[m] for r in acc[(k, env_id)]])) for m in ("rms", "max", "success")}
            for env_id in ids
        }
        out.append({"options": c, "ids": per_id})
    return out


def score(result: dict[str, Any], reference: dict[str, Any], strict: bool = True) -> float:
    """½·(RMS/RMS_ref + max/max_ref) averaged over the ids; inf where it succeeds less often than ``reference`` on
    an id, or (``strict``) where its e3 RMS or e3 max is larger there."""
    total = 0.0
    for env_id, m in result["ids"].items():
        p = reference["ids"][env_id]
        if m["success"] < p["success"] or (strict and (m["rms"] > p["rms"] or m["max"] > p["max"])):
            return math.inf
        total += 0.5 * (m["rms"] / p["rms"] + m["max"] / p["max"])
    return total / len(result["ids"])


def cells(result: dict[str, Any]) -> str:
    """A table row's cells of :func:`evaluate`'s result: ``e3 RMS / e3 max, success`` per id."""
    return " | ".join(f"{m['rms']:.2f} / {m['max']:.1f}, {m['success']:.2f}" for m in result["ids"].values())


__all__ = ["PLAIN", "TUNE_SEEDS", "cells", "episode", "evaluate", "score"]
