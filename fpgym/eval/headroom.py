"""The headroom report: per id × information track × level, what is left to learn (docs/benchmark.md, "Headroom").

Within a track (:mod:`fpgym.policies.tracks`), the **strongest baseline** is, per metric, the best of its classical
baselines over the protocol's evaluation seeds (the lowest mean e3 RMS; the highest success rate); the
**reference** is the best of its privileged controllers, per metric. The **gap** is

* on e3 RMS: ``strongest / reference`` (≥ 1.5: headroom), and
* on success: ``reference − strongest`` (≥ 0.2: headroom),

each with a 95 % paired bootstrap interval over the seeds (the same seeds for every controller: each resample
draws seeds, not episodes of one controller). The **reference is upper** where it is at least as good as every
baseline of its track on e3 RMS and on success — no baseline beats it beyond the 95 % paired interval (a tie within
the seeds' noise, or within :data:`UPPER_TOLERANCE`, counts as upper); where one does, there is no upper reference
at that cell, and the report says so. The **normalised scores** of a policy on an id and track put 0 at the paper's
expert and 1 at the reference, at the id's headline level: on e3 RMS ``(e3_expert − e3_policy) / (e3_expert −
e3_reference)``, and on success ``(success_policy − success_expert) / (success_reference − success_expert)`` (on the
ids where the two differ); their aggregates over the ids (IQM, optimality gap, probability of improvement over the
expert, with stratified-bootstrap intervals) are :mod:`rliable`'s (:func:`aggregates`).

``python baselines/evaluate.py --headroom [--env ...] [--randomize ...] [--docs FILE ...]`` runs it; the report goes
between :data:`BEGIN` and :data:`END` of a page, its headline rows (:func:`headline_table`) between
:data:`HEADLINE_BEGIN` and :data:`HEADLINE_END` (:func:`write_docs`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from fpgym.eval.protocol import BOOTSTRAP_RESAMPLES, EVAL_SEEDS, id_levels
from fpgym.eval.protocol import between as protocol_between
from fpgym.policies.tracks import Track, tracks_for
from fpgym.registration import headline_level, levels_of

E3 = "force_err_rms_n"
SUCCESS = "success"
E3_GAP = 1.5
"""Headroom on e3 RMS: the strongest baseline's at least this many times the reference's."""
SUCCESS_GAP = 0.2
"""Headroom on success: the reference's success rate at least this much above the strongest baseline's."""
UPPER_TOLERANCE = 0.02
"""A baseline better than the reference by less than this fraction of its e3 RMS leaves it upper (the two are one
controller at the nominal level, with and without the truth it does not need there)."""


def headroom_jobs(
    env_ids: Sequence[str], levels: Sequence[str] | None = None, seeds: Sequence[int] = EVAL_SEEDS
) -> list[tuple[str, str, int, str]]:
    """Every episode the report needs: per id, each of its tracks' baselines and references, per level (default:
    the id's own, :func:`fpgym.eval.protocol.id_levels`) and seed (a controller shared by two tracks runs once)."""
    jobs = []
    for env_id in env_ids:
        names: list[str] = []
        for t in tracks_for(env_id):
            names += [n for n in (*t.baselines_for(env_id), *t.references) if n not in names]
        own = id_levels(env_id, levels)
        jobs += [(env_id, name, int(seed), level) for name in names for level in own for seed in seeds]
    return jobs


def _by_seed(rows: Sequence[dict[str, Any]], env_id: str, policy: str, level: str, key: str) -> dict[int, float]:
    return {  # the finite values only (an episode without a scored contact has no e3)
        int(r["seed"]): float(r[key])
        for r in rows
        if r["env"] == env_id
        and r["policy"] == policy
        and r.get("randomize", "none") == level
        and math.isfinite(float(r[key]))
    }


def _paired(
    values: Sequence[dict[int, float]], statistic: Any, resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0
) -> tuple[float, float, float]:
    """``statistic(*means)`` of the controllers' values on their common seeds and its 95 % paired percentile
    bootstrap interval (seeds resampled together)."""
    seeds = sorted(set.intersection(*(set(v) for v in values)))
    if not seeds:
        return math.nan, math.nan, math.nan
    x = np.array([[v[s] for s in seeds] for v in values])  # controllers × seeds
    point = float(statistic(*x.mean(axis=1)))
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, len(seeds), size=(resamples, len(seeds)))
    boot = np.array([statistic(*x[:, p].mean(axis=1)) for p in picks], dtype=float)
    boot = boot[np.isfinite(boot)]
    if not boot.size:
        return point, math.nan, math.nan
    return point, float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))


def _ratio(a: float, b: float) -> float:
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.nan
    return a / b if b > 0 else (math.inf if a > 0 else 1.0)


def cell(rows: Sequence[dict[str, Any]], env_id: str, t: Track, level: str) -> dict[str, Any] | None:
    """The report's record of one id × track × level (``None``: its controllers have no rows there)."""
    baselines = [n for n in t.baselines_for(env_id) if _by_seed(rows, env_id, n, level, E3)]
    references = [n for n in t.references if _by_seed(rows, env_id, n, level, E3)]
    if not baselines or not references:
        return None
    e3 = {n: _by_seed(rows, env_id, n, level, E3) for n in (*baselines, *references)}
    ok = {n: _by_seed(rows, env_id, n, level, SUCCESS) for n in (*baselines, *references)}
    mean = lambda v: float(np.mean(list(v.values())))  # noqa: E731
    best_e3 = min(baselines, key=lambda n: mean(e3[n]))  # ties: the first in the track's order
    best_ok = max(baselines, key=lambda n: mean(ok[n]))
    ref_e3 = min(references, key=lambda n: mean(e3[n]))  # the best reference per metric
    ref_ok = max(references, key=lambda n: mean(ok[n]))
    ref = {E3: e3[ref_e3], SUCCESS: ok[ref_ok]}
    ratio = _paired([e3[best_e3], ref[E3]], _ratio)
    gap = _paired([ok[best_ok], ref[SUCCESS]], lambda a, b: b - a)
    upper = all(  # no baseline beats the reference beyond its 95 % interval (and by 2 %: e3), on either metric
        _paired([e3[n], ref[E3]], _ratio)[2] >= 1.0 - UPPER_TOLERANCE
        and _paired([ok[n], ref[SUCCESS]], lambda a, b: b - a)[2] >= 0.0
        for n in baselines
    )
    return {
        "env": env_id,
        "track": t.name,
        "level": level,
        "episodes": len(ref[E3]),
        "baselines": {n: {"e3_rms_n": mean(e3[n]), "success": mean(ok[n])} for n in baselines},
        "strongest_e3": best_e3,
        "strongest_success": best_ok,
        "reference": ref_e3,
        "reference_for_success": ref_ok,
        "reference_e3_rms_n": mean(ref[E3]),
        "reference_success": mean(ref[SUCCESS]),
        "e3_ratio": ratio,
        "success_gap": gap,
        "headroom": bool(ratio[0] >= E3_GAP or gap[0] >= SUCCESS_GAP),
        "reference_upper": bool(upper),
    }


def headroom(rows: Sequence[dict[str, Any]], levels: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """The report's records: every id of ``rows`` × its tracks × ``levels`` of it (default: all of the id's;
    :func:`cell`)."""
    out = []
    for env_id in dict.fromkeys(r["env"] for r in rows):
        own = levels_of(env_id)
        for t in tracks_for(env_id):
            for level in [lv for lv in own if levels is None or lv in levels]:
                record = cell(rows, env_id, t, level)
                if record is not None:
                    out.append(record)
    return out


def normalised_scores(
    rows: Sequence[dict[str, Any]],
    env_id: str,
    t: Track,
    policies: Sequence[str],
    level: str | None = None,
    metric: str = E3,
) -> dict[str, np.ndarray]:
    """Per policy, its normalised score on each common seed of ``env_id`` at ``level``: 0 at the expert's mean, 1 at
    the best reference's (:attr:`Track.references`, best by ``metric``'s mean). On e3 RMS (``metric=E3``) the score of
    a seed is ``(e3_expert − e3) / (mean e3_expert − mean e3_reference)``; on success (``metric=SUCCESS``) it is
    ``(success − success_expert) / (mean success_reference − mean success_expert)``, the expert's of the same seed.
    Empty where the expert and the reference do not differ (no gap to normalise by), or the reference is the
    worse. ``level``: default the id's headline level (:func:`fpgym.registration.headline_level`)."""
    level = level or headline_level(env_id)
    better = 1.0 if metric == SUCCESS else -1.0  # success: higher is better; e3: lower
    expert = _by_seed(rows, env_id, "expert", level, metric)
    known = [v for v in (_by_seed(rows, env_id, n, level, metric) for n in t.references) if v]
    ref = max(known, key=lambda v: better * float(np.mean(list(v.values())))) if known else {}
    span = better * float(np.mean(list(ref.values())) - np.mean(list(expert.values()))) if expert and ref else 0.0
    out = {}
    for p in policies:
        own = _by_seed(rows, env_id, p, level, metric)
        seeds = sorted(set(own) & set(expert))
        out[p] = np.array([better * (own[s] - expert[s]) / span for s in seeds]) if span > 0 and seeds else np.zeros(0)
    return out


def aggregates(
    scores: dict[str, dict[str, np.ndarray]], resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0
) -> dict[str, Any]:
    """rliable's aggregates over ids of normalised scores ``{policy: {env_id: per-seed scores}}``: per policy the
    IQM and the optimality gap (to 1, the reference) with 95 % stratified-bootstrap intervals, and the probability
    that it improves on the expert (``"expert"`` among the policies). Ids where a policy has no scores are left
    out for it. The bootstrap is seeded (``seed``), as the protocol's is: the same rows give the same intervals.

    Raises:
        fpgym.extras.MissingExtraError: rliable is not installed (the ``dev`` extra has it).
    """
    from fpgym.extras import require

    require("dev", "rliable", what="the headroom report's aggregates (fpgym.eval.headroom)")
    from rliable import library as rly
    from rliable import metrics

    ids = sorted(set.intersection(*(set(k for k, v in per.items() if v.size) for per in scores.values())))
    if not ids:
        return {}
    # rliable 1.2 with arch 7 ignores its random_state and draws from NumPy's global generator: seed that, and put
    # it back as it was afterwards (measured: random_state=RandomState(0) gave other intervals on every call)
    saved = np.random.get_state()
    np.random.seed(seed)
    try:
        return _aggregates(scores, ids, resamples, rly, metrics)
    finally:
        np.random.set_state(saved)


def _aggregates(
    scores: dict[str, dict[str, np.ndarray]], ids: list[str], resamples: int, rly: Any, metrics: Any
) -> dict[str, Any]:
    n = min(scores[p][i].size for p in scores for i in ids)
    matrices = {p: np.stack([scores[p][i][:n] for i in ids], axis=1) for p in scores}  # seeds × ids
    point, interval = rly.get_interval_estimates(
        matrices,
        lambda x: np.array([metrics.aggregate_iqm(x), metrics.aggregate_optimality_gap(x, 1.0)]),
        reps=resamples,
    )
    out: dict[str, Any] = {"ids": ids, "seeds": n}
    for p in matrices:
        out[p] = {
            "iqm": (float(point[p][0]), float(interval[p][0, 0]), float(interval[p][1, 0])),
            "optimality_gap": (float(point[p][1]), float(interval[p][0, 1]), float(interval[p][1, 1])),
        }
    if "expert" in matrices:
        pairs = {f"{p},expert": (matrices[p], matrices["expert"]) for p in matrices if p != "expert"}
        if pairs:
            poi, poi_ci = rly.get_interval_estimates(pairs, metrics.probability_of_improvement, reps=resamples)
            for key, value in poi.items():
                p = key.split(",")[0]
                lo, hi = np.ravel(poi_ci[key])[:2]
                out[p]["p_improve_on_expert"] = (float(np.ravel(value)[0]), float(lo), float(hi))
    return out


def _ci(value: tuple[float, float, float], fmt: str = "{:.2f}") -> str:
    v, lo, hi = value
    if not math.isfinite(v):
        return "∞" if v == math.inf else "–"
    return f"{fmt.format(v)} [{fmt.format(lo)}, {fmt.format(hi)}]"


def headroom_table(records: Sequence[dict[str, Any]]) -> str:
    """Markdown: one row per id × track × level."""
    head = (
        "| env | track | level | strongest e3 RMS [N] | reference e3 RMS [N] | e3 gap (× ref) | strongest success "
        "| reference success | success gap | headroom | reference upper |"
    )
    lines = [head, "|" + "---|" * 11]
    for r in records:
        best, ok = r["strongest_e3"], r["strongest_success"]
        level = f"{r['level']} (headline)" if r["level"] == headline_level(r["env"]) else r["level"]
        lines.append(
            f"| {r['env'].removeprefix('fpgym/')} | {r['track']} | {level} "
            f"| {r['baselines'][best]['e3_rms_n']:.3g} ({best}) | {r['reference_e3_rms_n']:.3g} ({r['reference']}) "
            f"| {_ci(r['e3_ratio'])} | {r['baselines'][ok]['success']:.2f} ({ok}) "
            f"| {r['reference_success']:.2f} ({r['reference_for_success']}) "
            f"| {_ci(r['success_gap'], '{:+.2f}')} | {'yes' if r['headroom'] else 'no'} "
            f"| {'yes' if r['reference_upper'] else 'no'} |"
        )
    return "\n".join(lines)


def aggregates_table(track_name: str, result: dict[str, Any]) -> str:
    """Markdown of :func:`aggregates` for one track."""
    lines = [
        f"| {track_name}: policy | IQM | optimality gap | P(improves on expert) |",
        "|---|---|---|---|",
    ]
    for p, r in result.items():
        if p in ("ids", "seeds"):
            continue
        poi = _ci(r["p_improve_on_expert"]) if "p_improve_on_expert" in r else "–"
        lines.append(f"| {p} | {_ci(r['iqm'])} | {_ci(r['optimality_gap'])} | {poi} |")
    return "\n".join(lines)


BEGIN, END = "<!-- headroom:begin -->", "<!-- headroom:end -->"
"""The lines of a docs page between which :func:`between` writes the report."""
HEADLINE_BEGIN, HEADLINE_END = "<!-- headroom-headline:begin -->", "<!-- headroom-headline:end -->"
"""The lines between which :func:`write_docs` writes the headline table (:func:`headline_table`: the README's)."""


def between(page: str, text: str, begin: str = BEGIN, end: str = END) -> str | None:
    """``page`` with what it holds between ``begin`` and ``end`` replaced by ``text`` (``None``: it has no ``begin``
    followed by an ``end``; :func:`fpgym.eval.protocol.between` with the report's markers by default)."""
    return protocol_between(page, text, begin, end)


def headline_table(records: Sequence[dict[str, Any]]) -> str:
    """Markdown: one row per id × track at the id's headline level (the report's short form)."""
    lines = [
        "| env | track | strongest baseline: e3 RMS [N], success | reference: e3 RMS [N], success | e3 gap (× ref) "
        "| success gap | headroom |",
        "|" + "---|" * 7,
    ]
    for r in records:
        if r["level"] != headline_level(r["env"]):
            continue
        best, ok = r["strongest_e3"], r["strongest_success"]
        lines.append(
            f"| {r['env'].removeprefix('fpgym/')} | {r['track']} "
            f"| {r['baselines'][best]['e3_rms_n']:.3g} ({best}), {r['baselines'][ok]['success']:.2f} ({ok}) "
            f"| {r['reference_e3_rms_n']:.3g}, {r['reference_success']:.2f} ({r['reference']}) "
            f"| {_ci(r['e3_ratio'])} | {_ci(r['success_gap'], '{:+.2f}')} | {'yes' if r['headroom'] else 'no'} |"
        )
    return "\n".join(lines)


def scores_table(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown: per id × track, each baseline's mean normalised score at the id's headline level, on e3 RMS and on
    success (:func:`normalised_scores`; "–" where the expert and the reference do not differ on it)."""
    lines = ["| env | track | policy | e3 score | success score |", "|---|---|---|---|---|"]
    for env_id in dict.fromkeys(r["env"] for r in rows):
        for t in tracks_for(env_id):
            names = t.baselines_for(env_id)
            e3 = normalised_scores(rows, env_id, t, names)
            ok = normalised_scores(rows, env_id, t, names, metric=SUCCESS)
            for n in names:
                cells = [f"{float(np.mean(v[n])):.2f}" if v[n].size else "–" for v in (e3, ok)]
                if cells != ["–", "–"]:
                    lines.append(f"| {env_id.removeprefix('fpgym/')} | {t.name} | {n} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


def has_markers(page: str) -> bool:
    """Whether :func:`write_docs` has somewhere to write in ``page``."""
    return any(between(page, "", b, e) is not None for b, e in ((BEGIN, END), (HEADLINE_BEGIN, HEADLINE_END)))


def write_docs(page: str, rows: Sequence[dict[str, Any]], levels: Sequence[str] | None = None) -> str | None:
    """``page`` with the report (:func:`report`) between :data:`BEGIN` and :data:`END` and the headline table
    (:func:`headline_table`) between :data:`HEADLINE_BEGIN` and :data:`HEADLINE_END`, wherever it has the markers
    (``None``: it has neither pair)."""
    if not has_markers(page):
        return None
    for begin, end, make in (
        (BEGIN, END, lambda: report(rows, levels)),
        (HEADLINE_BEGIN, HEADLINE_END, lambda: headline_table(headroom(rows, levels))),
    ):
        if between(page, "", begin, end) is not None:  # the report is made only for a page that has its markers
            page = between(page, make(), begin, end) or page
    return page


def report(rows: Sequence[dict[str, Any]], levels: Sequence[str] | None = None) -> str:
    """The headroom table (:func:`headroom_table`), the normalised scores per id (:func:`scores_table`) and, per track,
    the aggregates of its baselines' normalised scores over the ids, each at its headline level
    (:func:`aggregates_table`; ids whose headline level is not among ``levels`` are left out of them), as ``evaluate.py
    --headroom`` prints them."""
    from fpgym.policies.tracks import TRACKS

    parts = [
        headroom_table(headroom(rows, levels)),
        f"\n(over the evaluation seeds {EVAL_SEEDS[0]}–{EVAL_SEEDS[-1]}; gap: strongest / reference on e3 RMS and "
        f"reference − strongest on success, 95 % paired bootstrap intervals; headroom: e3 gap ≥ {E3_GAP:g} or "
        f"success gap ≥ {SUCCESS_GAP:g}; fpgym.eval.headroom)",
    ]
    ids = [i for i in dict.fromkeys(r["env"] for r in rows) if levels is None or headline_level(i) in levels]
    parts += [
        "",
        scores_table([r for r in rows if r["env"] in ids]),
        "\n(normalised scores per id at its headline level, the mean over the seeds: 0 the expert, 1 the track's best "
        "reference; fpgym.eval.headroom.normalised_scores)",
    ]
    for t in TRACKS:
        own = [i for i in ids if t in tracks_for(i)]
        names = [n for n in t.baselines if any(n in t.baselines_for(i) for i in own)]
        for metric, name in ((E3, "e3"), (SUCCESS, "success")):
            per: dict[str, dict[str, np.ndarray]] = {n: {} for n in names}
            for env_id in own:
                for n, v in normalised_scores(rows, env_id, t, t.baselines_for(env_id), metric=metric).items():
                    per[n][env_id] = v
            result = aggregates(per) if per else {}
            if not result:
                parts.append(f"\n({t.name}: no id differs in {name} between the expert and the reference)")
                continue
            parts.append(f"\n{aggregates_table(f'{t.name} ({name})', result)}")
            heads = ", ".join(f"`{lv}`" for lv in dict.fromkeys(headline_level(i) for i in result["ids"]))
            parts.append(
                f"\n(normalised {name} score at the headline level ({heads}), 0: the expert, 1: the best of "
                f"{', '.join(t.references)}; over the {len(result['ids'])} ids where the two differ and every "
                "baseline runs "
                f"({', '.join(i.removeprefix('fpgym/') for i in result['ids'])}) × {result['seeds']} seeds, "
                "rliable's stratified bootstrap)"
            )
    return "\n".join(parts)


__all__ = [
    "BEGIN",
    "E3_GAP",
    "END",
    "HEADLINE_BEGIN",
    "HEADLINE_END",
    "SUCCESS_GAP",
    "aggregates",
    "aggregates_table",
    "between",
    "cell",
    "has_markers",
    "headline_table",
    "headroom",
    "headroom_jobs",
    "headroom_table",
    "normalised_scores",
    "report",
    "scores_table",
    "write_docs",
]
