"""Tune the PUMA expert's force loop on the wrist sensor (``expert-wrist``) for its worst level, never below the plain
integral loop (``wrist-integral``).

The torque-split expert's normal-force loop, Δf = ki·∫(F_d − F) dt + kp·(F_d − F), runs on the wrist reading
instead of the current-based estimate, with two anti-windup rules that do not cap a genuine drift
(docs/torque_split.md, "With a wrist sensor"): out of contact (reading below ``contact_n``) the integral is held
within ±``free_integral_max_ns`` (what the tool may wind up in the air before it touches: the impact), in contact it
is free; and after a step where a drive's amplifier input reached its limit the integral does not grow in magnitude
(``saturation_hold``, conditional integration on the drives' limits).

Two stages, on the tuning seeds only (:data:`fpgym.eval.tuning.TUNE_SEEDS`, 50000–50005: neither the protocol's
evaluation nor its validation seeds):

1. **train**: every candidate of :data:`GRID` on the four PUMA ``-v1`` ids at ``train``; a candidate's train score is
   the mean over the ids of ½·(e3 RMS / RMS_floor + e3 max / max_floor), the floor being ``wrist-integral``'s
   figures; the :data:`SHORTLIST` best go on.
2. **every level**: the shortlist and the floor on every level of every PUMA id (``-v0``: none, train, test;
   ``-v1``: none, train, ood-near, ood-far). The winner is the candidate whose **worst** cell — the largest
   ½·(RMS ratio + max ratio) over the ids and levels — is smallest, among those that succeed at least as often as
   the floor in every cell (the mean breaks ties). It is :data:`fpgym.experts.WRIST_FORCE_LOOP`.

The script prints both tables, the winner, and the winner beside the floor and the former gains (``-v0`` tuning:
320 /s, 1.2, a ±0.1 N·s cap at all times) per id and level.

    python baselines/tune_wrist.py            # ≈ 15 min on 2 cores
    python baselines/tune_wrist.py --quick    # 2 candidates, 1 seed, 1 id, train then none: a smoke test
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from typing import Any

from fpgym.eval.tuning import TUNE_SEEDS, evaluate

PUMA_V1_IDS = ("fpgym/PumaPolish-v1", "fpgym/PumaDeburr-v1", "fpgym/PumaInsert-v1", "fpgym/PumaCurved-v1")
PUMA_V0_IDS = ("fpgym/PumaPolish-v0", "fpgym/PumaDeburr-v0", "fpgym/PumaInsert-v0", "fpgym/PumaCurved-v0")
GRID: dict[str, tuple[float, ...]] = {
    "force_ki": (160.0, 240.0, 320.0),
    "force_kp": (0.0, 0.3, 0.6, 1.2),
    "free_integral_max_ns": (0.03, 0.05, 0.1),
}
"""The searched values (36 candidates), each with ``contact_n`` = 2 N, no contact gate, no cap in contact and
``saturation_hold``. The former grid (``-v0``: ki 80–640 /s, kp 0.3–1.2, gates, caps 0.05–0.25 N·s) rang at
640 /s and found the gate delaying the insertion's first contact more than it spared."""
FIXED: dict[str, Any] = {
    "contact_gate_n": -math.inf,
    "force_integral_max_ns": math.inf,
    "contact_n": 2.0,
    "saturation_hold": True,
}
"""What every candidate shares: the integral moves at every force, is free in contact (from 2 N, ≈ 7 % of the
smallest task force), and is held at the drives' limits."""
SHORTLIST = 4
"""How many of stage 1's best go to stage 2."""
FORMER: dict[str, float] = {
    "force_ki": 320.0,
    "force_kp": 1.2,
    "contact_gate_n": -math.inf,
    "force_integral_max_ns": 0.1,
}
"""``expert-wrist``'s gains before this tuning (tuned on the ``-v0`` ``train`` level for the mean)."""
__all__ = ["FIXED", "FORMER", "GRID", "PUMA_V0_IDS", "PUMA_V1_IDS", "SHORTLIST", "main", "ratios", "worst"]


def ratios(result: dict[str, Any], floor: dict[str, Any]) -> dict[str, float]:
    """Per cell (an id's key of :func:`fpgym.eval.tuning.evaluate`'s result, here ``"id@level"``): ½·(e3 RMS / the
    floor's + e3 max / the floor's); ``inf`` where it succeeds less often than the floor."""
    out = {}
    for cell, m in result["ids"].items():
        p = floor["ids"][cell]
        out[cell] = math.inf if m["success"] < p["success"] else 0.5 * (m["rms"] / p["rms"] + m["max"] / p["max"])
    return out


def worst(result: dict[str, Any], floor: dict[str, Any]) -> tuple[float, float]:
    """The sort key of a candidate: its worst cell ratio (:func:`ratios`), then the mean."""
    r = list(ratios(result, floor).values())
    return max(r), sum(r) / len(r)


def _every_level(
    candidates: list[dict[str, Any]], ids: tuple[str, ...], seeds: tuple[int, ...], workers: int, quick: bool
) -> list[dict[str, Any]]:
    """:func:`fpgym.eval.tuning.evaluate` on every level of every id, merged into cells ``"id@level"``."""
    from fpgym.registration import levels_of

    merged: list[dict[str, Any]] = [{"options": c, "ids": {}} for c in candidates]
    for env_id in ids:
        for level in ("none",) if quick else levels_of(env_id):
            for m, r in zip(merged, evaluate(candidates, seeds, workers, (env_id,), level)):
                m["ids"][f"{env_id}@{level}"] = r["ids"][env_id]
    return merged


def _label(options: dict[str, Any]) -> str:
    return (
        f"ki {options['force_ki']:g}, kp {options['force_kp']:g}, "
        f"free ∫ {options.get('free_integral_max_ns', math.inf):g}, ∫max {options['force_integral_max_ns']:g}"
    )


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    from fpgym.experts.torque_split import WRIST_INTEGRAL_LOOP

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="2 candidates, 1 seed, 1 id (a smoke test)")
    args = parser.parse_args(argv)
    names = list(GRID)
    candidates = [{**dict(zip(names, values)), **FIXED} for values in itertools.product(*GRID.values())]
    seeds, v1_ids, all_ids, shortlist = TUNE_SEEDS, PUMA_V1_IDS, PUMA_V1_IDS + PUMA_V0_IDS, SHORTLIST
    if args.quick:
        candidates, seeds, v1_ids, shortlist = candidates[:2], TUNE_SEEDS[:1], PUMA_V1_IDS[:1], 1
        all_ids = v1_ids
    floor_options = dict(WRIST_INTEGRAL_LOOP)

    results = evaluate([floor_options, *candidates], seeds, args.workers, v1_ids)
    floor, rest = results[0], results[1:]
    short = [i.split("/")[-1] for i in v1_ids]
    print(f"stage 1: train level, {len(seeds)} tuning seeds per id; cells: e3 RMS / e3 max [N], success")
    print("| candidate | " + " | ".join(short) + " | train score |")
    print("|---" * (2 + len(short)) + "|")
    ranked = sorted(rest, key=lambda r: worst(r, floor)[1])
    for r in [floor, *ranked]:
        label = "wrist-integral (the floor)" if r is floor else _label(r["options"])
        cells = " | ".join(f"{m['rms']:.2f} / {m['max']:.1f}, {m['success']:.2f}" for m in r["ids"].values())
        print(f"| {label} | {cells} | {worst(r, floor)[1]:.3f} |")

    finalists = [r["options"] for r in ranked[:shortlist]]
    every = _every_level([floor_options, FORMER, *finalists], all_ids, seeds, args.workers, args.quick)
    floor_all, former_all, finals = every[0], every[1], every[2:]
    print(f"\nstage 2: the {len(finals)} best on every level of every PUMA id; ratio to the floor, worst cell, mean")
    print("| candidate | worst | its cell | mean |")
    print("|---|---|---|---|")
    for r in sorted([*finals, former_all], key=lambda r: worst(r, floor_all)):
        per_cell = ratios(r, floor_all)
        cell = max(per_cell, key=per_cell.get)
        name = "former expert-wrist" if r is former_all else _label(r["options"])
        bad, mean = worst(r, floor_all)
        print(f"| {name} | {bad:.3f} | {cell} | {mean:.3f} |")
    best = min(finals, key=lambda r: worst(r, floor_all))
    print("best:", {k: best["options"][k] for k in (*GRID, *FIXED)})

    print("\nvalidation: e3 RMS / e3 max [N], success per id and level (the tuning seeds)")
    print("| id | level | expert-wrist (tuned) | wrist-integral (the floor) | former expert-wrist |")
    print("|---|---|---|---|---|")
    for cell in floor_all["ids"]:
        env_id, level = cell.split("@")
        row = " | ".join(
            f"{m['rms']:.2f} / {m['max']:.1f}, {m['success']:.2f}"
            for m in (r["ids"][cell] for r in (best, floor_all, former_all))
        )
        print(f"| {env_id.split('/')[-1]} | {level} | {row} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
