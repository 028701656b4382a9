"""The benchmark protocol: what to train on, what to report on, which seeds, which statistics.

* **Splits**: train on the ``train`` randomisation level, report on ``test`` (disjoint parameter ranges,
  :mod:`fpgym.randomization`); ``none`` (the nominal env) is reported beside them.
* **Evaluation seeds**: :data:`EVAL_SEEDS`, the same 20 seeds for every id and level (``env.reset(seed=s)``).
  Training code must not reset its envs with them (``fpgym.training`` uses its own seeds).
* **Statistics** over the seeds of each (id, policy, level): the mean, the interquartile mean (IQM: the mean of
  the middle 50 %, robust to a few outlier episodes) and a 95 % percentile-bootstrap confidence interval of the
  mean (:data:`BOOTSTRAP_RESAMPLES` resamples, seeded) — the recommendations of Agarwal et al., "Deep RL at the
  edge of the statistical precipice" (NeurIPS 2021), without the ``rliable`` dependency.

``python baselines/evaluate.py --protocol [--policy ...] [--env ...]`` runs it and prints :func:`protocol_table`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

EVAL_SEEDS: tuple[int, ...] = tuple(range(20_000, 20_020))
"""The evaluation seeds of every id (20)."""
LEVELS: tuple[str, ...] = ("none", "train", "test")
"""The levels the protocol table reports (train on ``train``, report ``test``)."""
TRAIN_LEVEL, REPORT_LEVEL = "train", "test"
DEFAULT_POLICIES: tuple[str, ...] = ("expert", "zero", "random")
BOOTSTRAP_RESAMPLES = 2000
METRICS: tuple[tuple[str, str], ...] = (
    ("success", "success"),
    ("force_err_rms_n", "e3 RMS [N]"),
    ("force_err_max_n", "e3 max [N]"),
    ("pos_err_max_m", "e1 max [m]"),
)
"""The scorecard keys the table reports, with their column labels."""


def iqm(values: Sequence[float]) -> float:
    """Interquartile mean: the mean of the values between the 25th and 75th percentiles (a quarter of the
    sorted values cut from each end, fractions weighted)."""
    x = np.sort(np.asarray(values, dtype=float))
    n = len(x)
    if n == 0:
        return math.nan
    lo, hi = 0.25 * n, 0.75 * n
    weights = np.clip(np.minimum(np.arange(1, n + 1), hi) - np.maximum(np.arange(n), lo), 0.0, 1.0)
    return float(weights @ x / weights.sum())


def bootstrap_ci(values: Sequence[float], confidence: float = 0.95, resamples: int = BOOTSTRAP_RESAMPLES,
                 seed: int = 0) -> tuple[float, float]:
    """Percentile-bootstrap confidence interval of the mean (seeded: the same data give the same interval)."""
    x = np.asarray(values, dtype=float)
    if len(x) == 0:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), (resamples, len(x)))].mean(axis=1)
    alpha = (1.0 - confidence) / 2
    return float(np.quantile(means, alpha)), float(np.quantile(means, 1.0 - alpha))


def statistics(values: Sequence[float]) -> dict[str, float]:
    """``mean``, ``iqm``, ``ci_low``, ``ci_high`` of the finite values (``nan`` where there are none)."""
    x = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    low, high = bootstrap_ci(x)
    return {"mean": float(np.mean(x)) if x else math.nan, "iqm": iqm(x), "ci_low": low, "ci_high": high, "n": len(x)}


def protocol_jobs(env_ids: Sequence[str], policies: Sequence[str] = DEFAULT_POLICIES,
                  levels: Sequence[str] = LEVELS) -> list[tuple[str, str, int, str]]:
    """Every episode of the protocol: id × policy × level × :data:`EVAL_SEEDS` (policies an id's robot
    interface cannot run are left out: :func:`fpgym.evaluation.supports`)."""
    from fpgym.evaluation import supports

    return [(env_id, policy, seed, level) for env_id in env_ids for policy in policies if supports(policy, env_id)
            for level in levels for seed in EVAL_SEEDS]


def summarize(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One record per (id, policy, level): :func:`statistics` of every :data:`METRICS` key over its seeds."""
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["env"], row["policy"], row.get("randomize", "none")), []).append(row)
    out = []
    for (env_id, policy, level), group in groups.items():
        record: dict[str, Any] = {"env": env_id, "policy": policy, "randomize": level, "episodes": len(group)}
        for key, _ in METRICS:
            record[key] = statistics([float(r[key]) for r in group])
        out.append(record)
    return out


def _cell(stats: dict[str, float], fmt: str) -> str:
    if not stats["n"]:
        return "–"
    return (f"{fmt.format(stats['mean'])} / {fmt.format(stats['iqm'])} "
            f"[{fmt.format(stats['ci_low'])}, {fmt.format(stats['ci_high'])}]")


def protocol_table(summary: Sequence[dict[str, Any]]) -> str:
    """Markdown: one row per (id, policy, level); each cell ``mean / IQM [95 % CI]`` over the seeds."""
    head = "| env | policy | level | episodes | " + " | ".join(label for _, label in METRICS) + " |"
    lines = [head, "|" + "---|" * (4 + len(METRICS))]
    fmt = {"success": "{:.2f}", "pos_err_max_m": "{:.2e}"}
    for r in summary:
        cells = [_cell(r[key], fmt.get(key, "{:.3g}")) for key, _ in METRICS]
        lines.append(f"| {r['env'].removeprefix('fpgym/')} | {r['policy']} | {r['randomize']} | {r['episodes']} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines)
