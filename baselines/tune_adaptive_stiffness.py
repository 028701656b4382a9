"""Tune the IRB140's adaptive-stiffness force loop (``adaptive-stiffness``) on the ``-v1`` ``train`` level.

The loop is the thesis' PI force law with its axial gains adapted online to the contact's stiffness as the
controller measures it (:class:`fpgym.controllers.position_force.RlsStiffness`: recursive least squares of the
measured axial force against the axial position commanded a period earlier) and capped so that the loop gains
``k̂·K_P`` and ``k̂·K_I·T`` stay below ``a_max`` and ``b_max`` (:func:`~fpgym.controllers.position_force.
adaptive_gain_scales`; Jury's bound of the delayed loop is ``2a + b < 2``; docs/position_force.md, "Adaptive
stiffness"). Its two numbers are searched on :data:`GRID`, each candidate run on the three IRB140 surface ids
(``train``, the tuning seeds 50000–50005: neither the protocol's evaluation nor its validation seeds). A candidate's
score is the mean over the ids of ½·(e3 RMS / RMS_expert + e3 max / max_expert) relative to the fixed-gain
``expert``; a candidate that succeeds less often than the expert on an id does not count. The winner is
:data:`fpgym.experts.position_force.ADAPTIVE_KP_LOOP`, :data:`~fpgym.experts.position_force.ADAPTIVE_KI_LOOP`;
the script then validates it beside ``expert`` and ``expert-scheduled`` on every level (the same tuning seeds) and
prints them side by side.

    python baselines/tune_adaptive_stiffness.py             # ≈ 10 min on one core: the grid, the winner, every level
    python baselines/tune_adaptive_stiffness.py --quick     # 2 candidates, 1 seed, train only: a smoke test
    python baselines/tune_adaptive_stiffness.py --soft      # only the soft-workpiece probe (75 and 100 N/m)
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from typing import Any

from fpgym.eval import tuning
from fpgym.eval.tuning import TUNE_SEEDS

IRB140_SURFACE_IDS = ("fpgym/Irb140Polish-v1", "fpgym/Irb140Deburr-v1", "fpgym/Irb140Curved-v1")
GRID: tuple[tuple[float, float, float, float], ...] = tuple(
    (a, b, lam, z) for a, b in ((0.5, 0.5), (0.25, 1.0), (0.1, 1.0)) for lam in (0.9, 0.95, 0.99) for z in (1.0, 2.0)
)
"""The searched ceilings (a_max, b_max) of the proportional and integral loop gains [-], all inside Jury's bound
2a + b < 2 (b_max ≥ 0.75 leaves K_I at the thesis' value up to 5 kN/m), the surface-slope fit's forgetting λ and
its significance z [standard deviations]."""
REFERENCES: dict[str, dict[str, Any]] = {"expert": {}, "expert-scheduled": {"gain_schedule": True}}
"""The policies the winner is validated beside: the fixed-gain expert and the earlier scheduled one."""


def loop(a_max: float, b_max: float, slope_forgetting: float, significance: float) -> dict[str, Any]:
    """The adaptive loop's expert options at the ceilings ``a_max``, ``b_max`` and the slope fit's forgetting and
    significance."""
    return {
        "adaptive_stiffness": True,
        "adaptive_kp_loop": a_max,
        "adaptive_ki_loop": b_max,
        "adaptive_slope_forgetting": slope_forgetting,
        "adaptive_slope_significance": significance,
    }


SOFT_N_PER_M: tuple[float, ...] = (75.0, 100.0)
"""The soft workpieces the ``--soft`` probe runs at level ``none`` [N/m] (0.25× and 0.33× the nominal: the soft end of
``ood-near`` and of ``train``; the tuning seeds' ``ood-near`` and ``ood-far`` draws are all on the stiff side)."""


def evaluate(
    candidates: list[dict[str, Any]],
    seeds: Sequence[int],
    workers: int,
    ids: Sequence[str],
    level: str = "train",
    **env_kwargs: Any,
) -> list[dict[str, Any]]:
    """:func:`fpgym.eval.tuning.evaluate` for the IRB140's expert (no force-feedback option, no wrist-sensor kwarg:
    the IRB140 always reads its sensor)."""
    return tuning.evaluate(candidates, seeds, workers, ids, level, None, **env_kwargs)


def score(result: dict[str, Any], reference: dict[str, Any]) -> float:
    """½·(RMS/RMS_ref + max/max_ref) averaged over the ids; inf where it succeeds less often than ``reference``."""
    total = 0.0
    for env_id, m in result["ids"].items():
        p = reference["ids"][env_id]
        if m["success"] < p["success"]:
            return math.inf
        total += 0.5 * (m["rms"] / p["rms"] + m["max"] / p["max"])
    return total / len(result["ids"])


def cells(result: dict[str, Any]) -> str:
    """A table row's cells of :func:`evaluate`'s result: ``e3 RMS / e3 max, success`` per id."""
    return " | ".join(f"{m['rms']:.4f} / {m['max']:.3f}, {m['success']:.2f}" for m in result["ids"].values())


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    from fpgym.registration import levels_of

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="2 candidates on 1 seed, train only (a smoke test)")
    parser.add_argument("--soft", action="store_true", help="only the soft-workpiece probe of the default loop")
    args = parser.parse_args(argv)
    if args.soft:
        return soft_probe(TUNE_SEEDS[:2], args.workers)
    grid, seeds = (GRID[:2], TUNE_SEEDS[:1]) if args.quick else (GRID, TUNE_SEEDS)  # --quick: 2 candidates
    ids = IRB140_SURFACE_IDS
    short = [i.split("/")[-1] for i in ids]
    (reference,) = evaluate([REFERENCES["expert"]], seeds, args.workers, ids)
    results = evaluate([loop(*c) for c in grid], seeds, args.workers, ids)
    print(f"adaptive-stiffness loop, train level, {len(seeds)} seeds per id; e3 RMS / max [N], success")
    print("| a_max | b_max | slope λ | slope z | " + " | ".join(short) + " | score |")
    print("|---" * (5 + len(short)) + "|")
    print(f"| expert | | | | {cells(reference)} | 1.000 |")
    for (a, b, lam, z), r in zip(grid, results):
        print(f"| {a:g} | {b:g} | {lam:g} | {z:g} | {cells(r)} | {score(r, reference):.3f} |")
    best = min(results, key=lambda r: score(r, reference))
    chosen = {k: v for k, v in best["options"].items() if k != "adaptive_stiffness"}
    print("best:", chosen)
    levels = ("train",) if args.quick else levels_of(ids[0])
    print(f"\nvalidation on every level ({len(seeds)} seeds per id): e3 RMS / e3 max [N], success")
    print("| level | policy | " + " | ".join(short) + " |")
    print("|---" * (2 + len(short)) + "|")
    names = ["adaptive-stiffness (" + ", ".join(f"{v:g}" for v in chosen.values()) + ")", *REFERENCES]
    for level in levels:
        rows = evaluate([best["options"], *REFERENCES.values()], seeds, args.workers, ids, level)
        for name, r in zip(names, rows):
            print(f"| {level} | {name} | {cells(r)} |")
    if not args.quick:
        soft_probe(seeds[:2], args.workers)
    return 0


def soft_probe(seeds: Sequence[int], workers: int) -> int:
    """The default adaptive loop beside ``expert`` on the soft workpieces :data:`SOFT_N_PER_M` at level ``none``."""
    ids = IRB140_SURFACE_IDS
    print(f"\nsoft workpieces at level none ({len(seeds)} seeds per id): e3 RMS / e3 max [N], success")
    print("| stiffness [N/m] | policy | " + " | ".join(i.split("/")[-1] for i in ids) + " |")
    print("|---" * (2 + len(ids)) + "|")
    for k in SOFT_N_PER_M:
        rows = evaluate([{"adaptive_stiffness": True}, {}], seeds, workers, ids, "none", stiffness_n_per_m=k)
        for name, r in zip(("adaptive-stiffness", "expert"), rows):
            print(f"| {k:g} | {name} | {cells(r)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
