"""Tune the PUMA expert's force loop on the wrist sensor (``force_feedback="wrist"``) on the ``train`` level.

The torque-split expert's normal-force loop, Δf = ki·∫(F_d − F) dt + kp·(F_d − F), is run on the wrist reading
instead of the current-based estimate. Its four numbers — ``force_ki`` [1/s], ``force_kp`` [-],
``contact_gate_n`` (the integral moves only while the reading is at or above this [N]) and
``force_integral_max_ns`` (anti-windup: |∫| ≤ this [N·s]) — are searched on a grid, each candidate run on the
three PUMA ids (``wrist_sensor=True``, the ``train`` level, :data:`TUNE_SEEDS`: disjoint from the protocol's
evaluation and validation seeds). The reference is the straightforward loop on the sensor: the expert's own gain
(20 /s), no gating, no limit (``plain``). A candidate's score is the mean over the ids of its e3 RMS and e3 max
relative to ``plain``'s (½·(RMS/RMS_plain + max/max_plain)); only candidates at least as good as ``plain`` on
every id — e3 RMS, e3 max and success — count. The winner is :data:`fpgym.experts.WRIST_FORCE_LOOP`.

    python baselines/tune_wrist.py            # the grid (≈ 25 min on 2 cores), the table and the winner
    python baselines/tune_wrist.py --quick    # 3 candidates, 2 seeds: a smoke test
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys

from fpgym.eval.tuning import PLAIN, TUNE_SEEDS, cells, evaluate, score

PUMA_IDS = ("fpgym/PumaPolish-v0", "fpgym/PumaDeburr-v0", "fpgym/PumaInsert-v0")
GRID: dict[str, tuple[float, ...]] = {
    "force_ki": (80.0, 160.0, 320.0, 640.0),
    "force_kp": (0.3, 0.6, 1.2),
    "contact_gate_n": (-math.inf, 2.0),
    "force_integral_max_ns": (0.05, 0.1, 0.25),
}
"""The searched values (the product of the four: 72 candidates). Two earlier, wider grids (ki 20–160 /s, kp
0–0.6, limits 0.1 N·s–∞) had their best at their largest gains, showed that a limit of 1 N·s or more is never
reached, and that the gate delays the insertion's first contact (the peg hovers over the lower bottom) more than
it spares; at 640 /s the loop rings (docs/torque_split.md, "With a wrist sensor")."""
__all__ = ["GRID", "PLAIN", "PUMA_IDS", "TUNE_SEEDS", "main"]


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="3 candidates on 2 seeds (a smoke test)")
    args = parser.parse_args(argv)
    names = list(GRID)
    candidates = [dict(zip(names, values)) for values in itertools.product(*GRID.values())]
    seeds = TUNE_SEEDS
    if args.quick:
        candidates, seeds = candidates[:2], TUNE_SEEDS[:2]
    results = evaluate([PLAIN, *candidates], seeds, args.workers, PUMA_IDS)
    plain, rest = results[0], results[1:]
    short = [i.split("/")[-1].removesuffix("-v0") for i in PUMA_IDS]
    print(f"wrist force loop, train level, {len(seeds)} seeds per id; cells: e3 RMS / e3 max [N], success")
    print("| ki [1/s] | kp | gate [N] | ∫max [N·s] | " + " | ".join(short) + " | score |")
    print("|---" * (5 + len(short)) + "|")
    for r in [plain, *sorted(rest, key=lambda r: score(r, plain))]:
        o = r["options"]
        label = " (plain)" if r is plain else ""
        print(
            f"| {o['force_ki']:g}{label} | {o['force_kp']:g} | {o['contact_gate_n']:g} | "
            f"{o['force_integral_max_ns']:g} | {cells(r)} | {score(r, plain):.3f} |"
        )
    best = min(rest, key=lambda r: score(r, plain))
    print("best:", {k: v for k, v in best["options"].items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
