"""The evaluation protocol (the benchmark's rules): what to train on, what to report on, which seeds, which statistics.

* **Splits**: train on the ``train`` randomisation level, report on ``test`` (disjoint parameter ranges,
  :mod:`fpgym.randomization`); ``none`` (the nominal env) is reported beside them.
* **Evaluation seeds**: :data:`EVAL_SEEDS`, the same 20 seeds for every id and level (``env.reset(seed=s)``).
  Training code must not reset its envs with them (``fpgym.learn.rl_training`` uses its own seeds).
* **Validation seeds**: :data:`VALIDATION_SEEDS`, for model selection and early looks (``train.py``'s
  end-of-run scorecards), disjoint from the evaluation seeds and never reported.
* **Statistics** over the seeds of each (id, policy, level): the mean, the interquartile mean (IQM: the mean of
  the middle 50 %, robust to a few outlier episodes) and a 95 % percentile-bootstrap confidence interval of the
  mean (:data:`BOOTSTRAP_RESAMPLES` resamples, seeded) — the recommendations of Agarwal et al., "Deep RL at the
  edge of the statistical precipice" (NeurIPS 2021), without the ``rliable`` dependency. Over several training
  runs, :func:`run_statistics` resamples runs, then episodes within them (:func:`hierarchical_bootstrap_ci`), so
  that the spread between runs is not taken for episode noise.

``python baselines/evaluate.py --protocol [--policy ...] [--env ...]`` runs it and prints :func:`protocol_table`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from fpgym.randomization import LEVELS as RANDOMIZATION_LEVELS

EVAL_SEEDS: tuple[int, ...] = tuple(range(20_000, 20_020))
"""The evaluation seeds of every id (20)."""
VALIDATION_SEEDS: tuple[int, ...] = tuple(range(30_000, 30_020))
"""Seeds for model selection and early looks during development (20; ``train.py``'s end-of-run scorecards):
disjoint from :data:`EVAL_SEEDS` and from the training envs' seeds (``fpgym.learn.rl_training.train_env_seed``: ≥ 10⁶),
so that looking at them does not tune on the reporting seeds. Never reported."""
LEVELS: tuple[str, ...] = RANDOMIZATION_LEVELS
"""Every level name, in the tables' order; an id runs those of its scheme (:func:`fpgym.registration.levels_of`:
``none``, ``train``, ``test`` on ``-v0``; ``none``, ``train``, ``ood-near``, ``ood-far`` on ``-v1``)."""
TRAIN_LEVEL, REPORT_LEVEL = "train", "test"
"""Learners train on ``train``; ``REPORT_LEVEL`` is the ``-v0`` ids' headline level (an id's own:
:func:`fpgym.registration.headline_level`, ``train`` on ``-v1``: new seeds of the training distribution)."""
DEFAULT_POLICIES: tuple[str, ...] = (
    "expert",
    "observer",
    "expert-wrist",
    "wrist-integral",
    "adaptive-stiffness",
    "jam-aware",
    "privileged",
    "privileged-wrist",
    "privileged-integral",
    "privileged-observer",
    "zero",
    "random",
)
"""``--protocol``'s policies: :data:`fpgym.policies.registry.CLASSICAL` in its order, then ``zero`` and ``random``
(written out, so that importing the protocol does not import the controllers; tests/eval/test_benchmark.py holds
the two together)."""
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


def bootstrap_ci(
    values: Sequence[float], confidence: float = 0.95, resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0
) -> tuple[float, float]:
    """Percentile-bootstrap confidence interval of the mean (seeded: the same data give the same interval)."""
    x = np.asarray(values, dtype=float)
    if len(x) == 0:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), (resamples, len(x)))].mean(axis=1)
    alpha = (1.0 - confidence) / 2
    return float(np.quantile(means, alpha)), float(np.quantile(means, 1.0 - alpha))


def _iqm_rows(x: np.ndarray, n: np.ndarray) -> np.ndarray:
    """:func:`iqm` of each row of ``x``, of its ``n[i]`` values (the row's other entries are ``inf``)."""
    x = np.sort(x, axis=1)
    j = np.arange(x.shape[1])[None, :]
    lo, hi = 0.25 * n[:, None], 0.75 * n[:, None]
    weights = np.clip(np.minimum(j + 1, hi) - np.maximum(j, lo), 0.0, 1.0)
    return (weights * np.where(weights > 0, x, 0.0)).sum(axis=1) / weights.sum(axis=1)


def hierarchical_bootstrap_ci(
    groups: Sequence[Sequence[float]],
    confidence: float = 0.95,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = 0,
    statistic: str = "mean",
) -> tuple[float, float]:
    """Percentile-bootstrap confidence interval over training runs: each resample draws as many runs as there
    are, with replacement, then each drawn run's episodes, with replacement; the statistic is the ``mean`` (or
    ``iqm``) of the pooled resample. Unlike :func:`bootstrap_ci` of the pooled episodes, it carries the spread
    between runs (seeded: the same data give the same interval).

    Args:
        groups: one sequence of episode values per run (empty runs are left out).
        confidence: the interval's coverage.
        resamples: bootstrap resamples.
        seed: the resampling seed.
        statistic: ``"mean"`` or ``"iqm"`` of each pooled resample.

    Returns:
        ``(low, high)``; ``(nan, nan)`` without values; with one run, :func:`bootstrap_ci` of its values (mean).
    """
    if statistic not in ("mean", "iqm"):
        raise ValueError(f"statistic must be 'mean' or 'iqm', got {statistic!r}")
    runs = [np.asarray(g, dtype=float) for g in groups if len(g)]
    if not runs:
        return math.nan, math.nan
    if len(runs) == 1 and statistic == "mean":
        return bootstrap_ci(runs[0], confidence, resamples, seed)
    k, sizes = len(runs), np.array([len(r) for r in runs])
    width = int(sizes.max())
    padded = np.zeros((k, width))
    for i, r in enumerate(runs):
        padded[i, : len(r)] = r
    rng = np.random.default_rng(seed)
    stats = np.empty(resamples)
    block = max(1, 1_000_000 // (k * width))  # resamples per block: ≤ 10⁶ drawn values in memory
    for start in range(0, resamples, block):
        b = min(block, resamples - start)
        chosen = rng.integers(0, k, (b, k))  # runs
        n = sizes[chosen]  # (b, k)
        episodes = np.minimum((rng.random((b, k, width)) * n[..., None]).astype(int), n[..., None] - 1)
        values = padded[chosen[..., None], episodes]  # (b, k, width): each drawn run's episodes, resampled
        used = np.arange(width) < n[..., None]
        if statistic == "mean":
            stats[start : start + b] = (values * used).sum(axis=(1, 2)) / used.sum(axis=(1, 2))
        else:
            flat = np.where(used, values, np.inf).reshape(b, -1)
            stats[start : start + b] = _iqm_rows(flat, used.reshape(b, -1).sum(axis=1))
    alpha = (1.0 - confidence) / 2
    return float(np.quantile(stats, alpha)), float(np.quantile(stats, 1.0 - alpha))


def run_statistics(groups: Sequence[Sequence[float]]) -> dict[str, float]:
    """:func:`statistics` over training runs: ``mean`` and ``iqm`` of all finite episode values pooled,
    ``ci_low``, ``ci_high`` of the :func:`hierarchical_bootstrap_ci` (runs, then episodes), ``n`` (episodes) and
    ``runs`` (runs with a finite value); ``nan`` where there are none. With one run it is :func:`statistics`."""
    runs = [[float(v) for v in g if v is not None and math.isfinite(float(v))] for g in groups]
    runs = [r for r in runs if r]
    pooled = [v for r in runs for v in r]
    low, high = hierarchical_bootstrap_ci(runs)
    return {
        "mean": float(np.mean(pooled)) if pooled else math.nan,
        "iqm": iqm(pooled),
        "ci_low": low,
        "ci_high": high,
        "n": len(pooled),
        "runs": len(runs),
    }


def statistics(values: Sequence[float]) -> dict[str, float]:
    """``mean``, ``iqm``, ``ci_low``, ``ci_high`` of the finite values (``nan`` where there are none)."""
    x = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    low, high = bootstrap_ci(x)
    return {"mean": float(np.mean(x)) if x else math.nan, "iqm": iqm(x), "ci_low": low, "ci_high": high, "n": len(x)}


def id_levels(env_id: str, levels: Sequence[str] | None = None) -> tuple[str, ...]:
    """The levels to run an id at: all of its scheme's (``levels`` ``None``), or ``levels``, each checked to be one
    of its scheme's.

    Raises:
        ValueError: a level the id does not have, naming the id and its levels.
    """
    from fpgym.registration import levels_of

    own = levels_of(env_id)
    if levels is None:
        return own
    missing = [lv for lv in levels if lv not in own]
    if missing:
        raise ValueError(f"{env_id} has no level {', '.join(map(repr, missing))}; its levels are {', '.join(own)}")
    return tuple(levels)


def protocol_jobs(
    env_ids: Sequence[str], policies: Sequence[str] = DEFAULT_POLICIES, levels: Sequence[str] | None = None
) -> list[tuple[str, str, int, str]]:
    """Every episode of the protocol: id × policy × level (default: each id's own, :func:`id_levels`) ×
    :data:`EVAL_SEEDS` (policies an id's robot interface cannot run are left out:
    :func:`fpgym.policies.registry.supports`)."""
    from fpgym.policies.registry import supports

    return [
        (env_id, policy, seed, level)
        for env_id in env_ids
        for policy in policies
        if supports(policy, env_id)
        for level in id_levels(env_id, levels)
        for seed in EVAL_SEEDS
    ]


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


STRONGEST = "strongest classical"
"""The policy name of :func:`strongest_classical`'s records (with its track: ``strongest classical (puma-wrist)``)."""
REFERENCE = "reference"
"""How the protocol table marks a track's privileged controller: a reference row, never a baseline."""


def _best_of(rows: list[dict[str, Any]], names: Sequence[str]) -> dict[str, Any]:
    record: dict[str, Any] = {"episodes": min(r["episodes"] for r in rows), "best": {}}
    for key, _ in METRICS:
        usable = sorted((r for r in rows if r[key]["n"]), key=lambda r: names.index(r["policy"]))  # ties: the first
        if not usable:  # in the track's order (the expert before its variants)
            record[key] = rows[0][key]
            continue
        pick = max if key == "success" else min
        best = pick(usable, key=lambda r: r[key]["mean"])
        record[key], record["best"][key] = best[key], best["policy"]
    return record


def strongest_classical(
    summary: Sequence[dict[str, Any]], classical: Sequence[str] | None = None
) -> list[dict[str, Any]]:
    """Per (id, level) and information track (:mod:`fpgym.policies.tracks`): the best of the track's classical
    baselines the summary holds *per metric* — the highest mean success, the lowest mean error — as one record named
    ``strongest classical (<track>)``, with ``track`` and ``best`` (the controller each metric came from). A track's
    privileged reference is never among them. Headroom is measured against it: a learned policy of a track beats the
    classical state of the art on a metric only where it beats its track's row.

    Args:
        summary: :func:`summarize`'s records.
        classical: instead of the tracks, one set of controllers to take the best of (a record per (id, level),
            named :data:`STRONGEST`, ``track`` ``None``).
    """
    from fpgym.policies.tracks import tracks_for

    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in summary:
        groups.setdefault((r["env"], r["randomize"]), []).append(r)
    out = []
    for (env_id, level), rows in groups.items():
        sets = (
            [(None, tuple(classical))]
            if classical is not None
            else [(t.name, t.baselines_for(env_id)) for t in tracks_for(env_id)]
        )
        for name, names in sets:
            own = [r for r in rows if r["policy"] in names]
            if not own:
                continue
            label = STRONGEST if name is None else f"{STRONGEST} ({name})"
            out.append({"env": env_id, "policy": label, "randomize": level, "track": name, **_best_of(own, names)})
    return out


def _cell(stats: dict[str, float], fmt: str) -> str:
    if not stats["n"]:
        return "–"
    return (
        f"{fmt.format(stats['mean'])} / {fmt.format(stats['iqm'])} "
        f"[{fmt.format(stats['ci_low'])}, {fmt.format(stats['ci_high'])}]"
    )


def protocol_table(summary: Sequence[dict[str, Any]], strongest: bool = True) -> str:
    """Markdown: one row per (id, level, policy), in that order; each cell ``mean / IQM [95 % CI]`` over the seeds; a
    track's privileged reference marked ``(reference)``; with ``strongest``, after each (id, level)'s rows the
    :func:`strongest_classical` row of each track with two or more baselines there, each cell naming the controller
    it is from."""
    from fpgym.policies.tracks import tracks_for

    head = "| env | policy | level | episodes | " + " | ".join(label for _, label in METRICS) + " |"
    lines = [head, "|" + "---|" * (4 + len(METRICS))]
    fmt = {"success": "{:.2f}", "pos_err_max_m": "{:.2e}"}
    rows = [r for r in summary if not r["policy"].startswith(STRONGEST)]
    envs = list(dict.fromkeys(r["env"] for r in rows))
    seen = list(dict.fromkeys(r["policy"] for r in rows))  # the protocol's policies in its order, then the others
    policies = sorted(
        seen, key=lambda p: (DEFAULT_POLICIES.index(p) if p in DEFAULT_POLICIES else len(seen), seen.index(p))
    )
    level_order = {lv: i for i, lv in enumerate(LEVELS)}
    rows.sort(
        key=lambda r: (envs.index(r["env"]), level_order.get(r["randomize"], len(LEVELS)), policies.index(r["policy"]))
    )
    references = {env_id: {n for t in tracks_for(env_id) for n in t.references} for env_id in envs}
    if strongest:
        best: dict[tuple[str, str], list[dict[str, Any]]] = {}
        for r in strongest_classical(rows):
            present = {x["policy"] for x in rows if (x["env"], x["randomize"]) == (r["env"], r["randomize"])}
            track = next(t for t in tracks_for(r["env"]) if t.name == r["track"])
            if len(present & set(track.baselines_for(r["env"]))) >= 2:
                best.setdefault((r["env"], r["randomize"]), []).append(r)
        ordered: list[dict[str, Any]] = []
        for i, r in enumerate(rows):
            ordered.append(r)
            key = (r["env"], r["randomize"])
            last = i + 1 == len(rows) or (rows[i + 1]["env"], rows[i + 1]["randomize"]) != key
            if last:
                ordered += best.get(key, [])
        rows = ordered
    for r in rows:
        cells = [_cell(r[key], fmt.get(key, "{:.3g}")) for key, _ in METRICS]
        name = r["policy"]
        if name.startswith(STRONGEST):
            cells = [f"{c} ({r['best'][key]})" if key in r["best"] else c for c, (key, _) in zip(cells, METRICS)]
        elif name in references.get(r["env"], ()):
            name = f"{name} ({REFERENCE})"
        lines.append(
            f"| {r['env'].removeprefix('fpgym/')} | {name} | {r['randomize']} | {r['episodes']} | "
            + " | ".join(cells)
            + " |"
        )
    return "\n".join(lines)


TRACKS_BEGIN, TRACKS_END = "<!-- protocol-tracks:begin -->", "<!-- protocol-tracks:end -->"
"""The lines of a page between which :func:`write_track_tables` writes the per-track tables."""


def between(page: str, text: str, begin: str, end: str) -> str | None:
    """``page`` with what it holds between ``begin`` and ``end`` replaced by ``text`` (``None``: it has no ``begin``
    followed by an ``end``)."""
    head, sep, rest = page.partition(begin)
    _, sep2, tail = rest.partition(end)
    if not (sep and sep2):
        return None
    return f"{head}{begin}\n{text}\n{end}{tail}"


def track_tables(summary: Sequence[dict[str, Any]]) -> str:
    """Markdown: per information track (:mod:`fpgym.policies.tracks`), one table of its baselines and references on
    every id of its robot, a column per level; each cell ``e3 RMS mean [95 % CI] · success`` over the seeds (``–``:
    not run). The references are marked ``(reference)`` and come after the baselines; a policy that is neither (zero,
    random, a learned one) is not a row."""
    from fpgym.policies.tracks import tracks_for
    from fpgym.registration import headline_level

    by_key = {(r["env"], r["policy"], r["randomize"]): r for r in summary}
    envs = list(dict.fromkeys(r["env"] for r in summary))
    out: list[str] = []
    seen: list[str] = []
    for env_id in envs:
        for t in tracks_for(env_id):
            if t.name not in seen:
                seen.append(t.name)
    for name in seen:
        t_envs = [e for e in envs if any(t.name == name for t in tracks_for(e))]
        levels = [lv for lv in LEVELS if any(k[0] in t_envs and k[2] == lv for k in by_key)]
        lines = [
            f"**{name}** (e3 RMS [N], mean [95 % CI] · success; {len(EVAL_SEEDS)} evaluation seeds per cell)",
            "",
            "| env | policy | " + " | ".join(levels) + " |",
            "|" + "---|" * (2 + len(levels)),
        ]
        for env_id in t_envs:
            t = next(t for t in tracks_for(env_id) if t.name == name)
            policies = [(p, "") for p in t.baselines_for(env_id)] + [(p, f" ({REFERENCE})") for p in t.references]
            for policy, mark in policies:
                cells = []
                for lv in levels:
                    r = by_key.get((env_id, policy, lv))
                    if r is None:
                        cells.append("–")
                        continue
                    e3, ok = r["force_err_rms_n"], r["success"]
                    e3_text = f"{e3['mean']:.3g} [{e3['ci_low']:.3g}, {e3['ci_high']:.3g}]" if e3["n"] else "–"
                    cells.append(f"{e3_text} · {ok['mean']:.2f}")
                if set(cells) != {"–"}:
                    lines.append(f"| {env_id.removeprefix('fpgym/')} | {policy}{mark} | " + " | ".join(cells) + " |")
        heads = sorted({headline_level(e) for e in t_envs})
        lines.append("")
        lines.append(f"Headline level: {', '.join(heads)}.")
        out.append("\n".join(lines))
    return "\n\n".join(out)


def write_track_tables(page: str, summary: Sequence[dict[str, Any]]) -> str | None:
    """``page`` with :func:`track_tables` between :data:`TRACKS_BEGIN` and :data:`TRACKS_END` (``None``: it has no
    such lines)."""
    if between(page, "", TRACKS_BEGIN, TRACKS_END) is None:
        return None
    return between(page, track_tables(summary), TRACKS_BEGIN, TRACKS_END)
