"""Tune the plain integral force loop on the PUMA's wrist sensor (``wrist-integral``) on the ``-v1`` ``train`` level.

The loop is the torque-split expert's normal-force loop, Δf = ki·∫(F_d − F) dt, run on the wrist reading, with no
proportional term, no contact gate and no integral limit: the straightforward loop a control engineer writes first,
and the floor every wrist controller must clear. Its one number, the integral gain ``force_ki`` [1/s], is searched
on :data:`GAINS`, each candidate run on the four PUMA ``-v1`` ids (``wrist_sensor=True``, ``train``, the tuning seeds
50000–50005: neither the protocol's evaluation nor its validation seeds). A candidate's score is the mean over the
ids of ½·(e3 RMS / RMS₂₀ + e3 max / max₂₀), relative to the sensorless expert's own gain (20 /s); a candidate that
succeeds less often than that on an id does not count. The winner is
:data:`fpgym.experts.torque_split.WRIST_INTEGRAL_LOOP`; the script then validates it beside ``expert-wrist`` on every
level (the same tuning seeds) and prints the two side by side.

    python baselines/tune_wrist_integral.py             # ≈ 3 min on 2 cores: the grid, the winner, every level
    python baselines/tune_wrist_integral.py --quick     # 2 gains, 1 seed, 1 id, train only: a smoke test
"""

from __future__ import annotations

import argparse
import math
import sys

from fpgym.eval.tuning import TUNE_SEEDS, cells, evaluate, score

PUMA_V1_IDS = ("fpgym/PumaPolish-v1", "fpgym/PumaDeburr-v1", "fpgym/PumaInsert-v1", "fpgym/PumaCurved-v1")
GAINS: tuple[float, ...] = (20.0, 40.0, 80.0, 160.0, 320.0)
"""The searched integral gains [1/s]: from the sensorless expert's own up to the tuned wrist loop's (at 640 /s that
loop rings: docs/torque_split.md, "With a wrist sensor")."""


def loop(ki: float) -> dict[str, float]:
    """The plain integral loop's options at gain ``ki`` [1/s]."""
    return {"force_ki": ki, "force_kp": 0.0, "contact_gate_n": -math.inf, "force_integral_max_ns": math.inf}


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    from fpgym.experts.torque_split import WRIST_FORCE_LOOP
    from fpgym.registration import levels_of

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="2 gains on 1 seed and 1 id, train only (a smoke test)")
    args = parser.parse_args(argv)
    gains, seeds = (GAINS[:2], TUNE_SEEDS[:1]) if args.quick else (GAINS, TUNE_SEEDS)
    ids = PUMA_V1_IDS[:1] if args.quick else PUMA_V1_IDS
    results = evaluate([loop(k) for k in gains], seeds, args.workers, ids)
    reference = results[0]
    short = [i.split("/")[-1] for i in ids]
    print(f"plain integral loop on the wrist sensor, train level, {len(seeds)} seeds per id; e3 RMS / max [N], success")
    print("| ki [1/s] | " + " | ".join(short) + " | score |")
    print("|---" * (2 + len(short)) + "|")
    for r in results:
        print(f"| {r['options']['force_ki']:g} | {cells(r)} | {score(r, reference, strict=False):.3f} |")
    best = min(results, key=lambda r: score(r, reference, strict=False))
    print("best:", {"force_ki": best["options"]["force_ki"]})
    levels = ("train",) if args.quick else levels_of(ids[0])
    print(f"\nvalidation on every level ({len(seeds)} seeds per id): e3 RMS / e3 max [N], success")
    print("| level | loop | " + " | ".join(short) + " |")
    print("|---" * (2 + len(short)) + "|")
    for level in levels:
        rows = evaluate([best["options"], dict(WRIST_FORCE_LOOP)], seeds, args.workers, ids, level)
        for name, r in zip((f"wrist-integral (ki {best['options']['force_ki']:g})", "expert-wrist"), rows):
            print(f"| {level} | {name} | {cells(r)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
