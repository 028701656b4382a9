"""Tune the ``observer`` baseline (the torque-split force loop on a generalized-momentum observer) on the ``-v1``
``train`` level, after the friction identification's table.

1. **Identification**: on the four PUMA ``-v1`` ids' first tuning seed at every level, the per-joint Coulomb and
   viscous friction identified by the free-space excitation (:mod:`fpgym.experts.calibration`) beside the plant's
   (MuJoCo's ``dof_frictionloss`` and the ``<dcmotor>``'s damping × gear²) and the relative errors; then the same
   fit with the nominal friction, i.e. what the relative error would be without the calibration.
2. **Tuning**: the force loop's integral gain ``force_ki`` [1/s] on :data:`GAINS` at K_O = 50 /s, then the
   observer's gain ``observer_gain`` K_O [1/s] on :data:`OBSERVER_GAINS` at the best ``force_ki``, then
   :data:`EXTRAS` (two integral limits, a proportional term, a contact gate) at the best of those; each candidate
   run on the four PUMA ``-v1`` ids (``train``, the tuning seeds 50000–50005: neither the protocol's evaluation nor
   its validation seeds). A candidate's score is the mean over the ids of
   ½·(e3 RMS / RMS_expert + e3 max / max_expert) relative to the paper's sensorless ``expert``; a candidate that
   succeeds less often than it on an id does not count. The winner is
   :data:`fpgym.experts.observer.OBSERVER_FORCE_LOOP`.
3. **Validation**: the winner beside ``expert`` on every level (the same tuning seeds).

    python baselines/tune_observer.py --workers 1          # ≈ 17 min on one core (measured)
    python baselines/tune_observer.py --quick --workers 1  # 1 gain each, 1 seed, 1 id, train only: a smoke test
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

import numpy as np

from fpgym.eval.tuning import TUNE_SEEDS, cells, evaluate, score

PUMA_V1_IDS = ("fpgym/PumaPolish-v1", "fpgym/PumaDeburr-v1", "fpgym/PumaInsert-v1", "fpgym/PumaCurved-v1")
GAINS: tuple[float, ...] = (20.0, 40.0, 80.0, 160.0)
"""The searched force-loop integral gains [1/s]: from the sensorless expert's own up to half the wrist loop's."""
OBSERVER_GAINS: tuple[float, ...] = (25.0, 50.0, 100.0)
"""The searched observer gains K_O [1/s] (bandwidths of 4–16 Hz)."""
EXTRAS: tuple[dict[str, float], ...] = (
    {"force_integral_max_ns": 0.1},
    {"force_integral_max_ns": 1.0},
    {"force_kp": 0.5},
    {"contact_gate_n": 5.0},
    {"force_kp": 0.5, "contact_gate_n": 5.0},
)
"""Last, at the best gains: anti-windup limits of the force integral [N·s] (the wrist loop's 0.1, which keeps the
insertion's impact down, and 10× that), a proportional term [-], a contact gate [N] (the integral moves only while
the estimate is at least this: no wind-up with the peg in the air), and the last two together."""


def identification_rows(ids: tuple[str, ...], levels: tuple[str, ...], seed: int) -> list[dict[str, Any]]:
    """Per id and level: the plant's and the identified friction and mass scale (and the nominal friction's
    errors), from the calibration run on the episode ``seed``'s plant."""
    import gymnasium as gym

    from fpgym.experts.calibration import identify, plant_friction

    rows = []
    for env_id in ids:
        for level in levels:
            env = gym.make(env_id, randomize=level)
            obs, info = env.reset(seed=seed)
            coulomb, viscous = plant_friction(env)  # before the run: the same plant
            nominal = env.unwrapped.robot.drives
            fit, rec = identify(env, obs)
            rows.append(
                {
                    "id": env_id,
                    "level": level,
                    "coulomb": coulomb,
                    "viscous": viscous,
                    "fit": fit,
                    "mass_scale": info["randomization"]["mass_scale"],
                    "nominal_coulomb": np.array([d.joint_coulomb for d in nominal]),
                    "nominal_viscous": np.array([d.joint_damping for d in nominal]),
                    "touching": rec.touching_steps,
                }
            )
            env.close()
    return rows


def print_identification(rows: list[dict[str, Any]]) -> None:
    """The identification table (markdown): joint, plant / identified Coulomb and viscous, relative errors."""
    print("friction identification (calibration run on the episode's plant; joint side)")
    print("| id | level | joint | Fc plant / id [N·m] | err | Fv plant / id [N·m·s/rad] | err | nominal Fc err |")
    print("|---|---|---|---|---|---|---|---|")
    worst = 0.0
    for r in rows:
        fit = r["fit"]
        for j in range(len(fit.coulomb_nm)):
            ec = fit.coulomb_nm[j] / r["coulomb"][j] - 1.0
            ev = fit.viscous_nms[j] / r["viscous"][j] - 1.0
            en = r["nominal_coulomb"][j] / r["coulomb"][j] - 1.0
            worst = max(worst, abs(ec), abs(ev))
            print(
                f"| {r['id'].split('/')[-1]} | {r['level']} | {j + 1} | {r['coulomb'][j]:.3f} / {fit.coulomb_nm[j]:.3f}"
                f" | {100 * ec:+.2f} % | {r['viscous'][j]:.2f} / {fit.viscous_nms[j]:.2f} | {100 * ev:+.2f} % "
                f"| {100 * en:+.1f} % |"
            )
    print(
        "mass scale (plant / identified):",
        ", ".join(
            f"{r['id'].split('/')[-1]} {r['level']} {r['mass_scale']:.3f} / {r['fit'].mass_scale:.3f}" for r in rows
        ),
    )
    print("steps in contact during the excitations:", sum(r["touching"] for r in rows))
    print(f"largest relative error: {100 * worst:.2f} % (target 20 %)")


def loop(ki: float, observer_gain: float) -> dict[str, float]:
    """The observer loop's options at force-loop gain ``ki`` [1/s] and observer gain ``observer_gain`` [1/s]: the
    observer's own settings of :data:`~fpgym.experts.observer.OBSERVER_FORCE_LOOP`, a plain integral force loop (no
    proportional term, gate or limit)."""
    from fpgym.experts.observer import OBSERVER_FORCE_LOOP, OBSERVER_OPTIONS

    own = {k: OBSERVER_FORCE_LOOP[k] for k in OBSERVER_OPTIONS}
    plain = {"force_kp": 0.0, "contact_gate_n": -math.inf, "force_integral_max_ns": math.inf}
    return {**own, **plain, "force_ki": ki, "observer_gain": observer_gain}


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    from fpgym.experts.observer import OBSERVER_FORCE_LOOP
    from fpgym.registration import levels_of

    def shipped(options: dict[str, Any]) -> str:
        return "yes" if all(OBSERVER_FORCE_LOOP[k] == v for k, v in options.items()) else "no"

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="1 gain each, 1 seed, 1 id, train only (a smoke test)")
    args = parser.parse_args(argv)
    ids = PUMA_V1_IDS[:1] if args.quick else PUMA_V1_IDS
    levels = ("train",) if args.quick else levels_of(ids[0])
    print_identification(identification_rows(ids[:1] if args.quick else ids, levels, TUNE_SEEDS[0]))

    gains, observer_gains = (GAINS[:1], OBSERVER_GAINS[1:2]) if args.quick else (GAINS, OBSERVER_GAINS)
    seeds = TUNE_SEEDS[:1] if args.quick else TUNE_SEEDS
    short = [i.split("/")[-1] for i in ids]
    reference = evaluate([{}], seeds, args.workers, ids, feedback="estimate")[0]
    k_o = 50.0  # stage 1's observer gain [1/s]
    results = evaluate([loop(ki, k_o) for ki in gains], seeds, args.workers, ids, feedback="observer")
    best = min(results, key=lambda r: score(r, reference, strict=False))
    more = [g for g in observer_gains if g != k_o]
    results += evaluate(
        [loop(best["options"]["force_ki"], g) for g in more], seeds, args.workers, ids, feedback="observer"
    )
    if not args.quick:
        best = min(results, key=lambda r: score(r, reference, strict=False))
        extras = [{**best["options"], **e} for e in EXTRAS]
        results += evaluate(extras, seeds, args.workers, ids, feedback="observer")
    print(f"\nobserver loop, train level, {len(seeds)} seeds per id; e3 RMS / max [N], success; score vs expert")
    print("| force_ki [1/s] | K_O [1/s] | max ∫ [N·s] | kp | gate [N] | " + " | ".join(short) + " | score |")
    print("|---" * (6 + len(short)) + "|")
    print(f"| expert | – | – | – | – | {cells(reference)} | 1 |")
    for r in results:
        o = r["options"]
        print(
            f"| {o['force_ki']:g} | {o['observer_gain']:g} | {o['force_integral_max_ns']:g} | {o['force_kp']:g} "
            f"| {o['contact_gate_n']:g} | {cells(r)} | {score(r, reference, strict=False):.3f} |"
        )
    best = min(results, key=lambda r: score(r, reference, strict=False))
    keys = ("force_ki", "observer_gain", "force_integral_max_ns", "force_kp", "contact_gate_n")
    print("best:", {k: best["options"][k] for k in keys})
    print("the shipped OBSERVER_FORCE_LOOP is this winner:", shipped(best["options"]))

    print(f"\nvalidation on every level ({len(seeds)} seeds per id): e3 RMS / e3 max [N], success")
    print("| level | policy | " + " | ".join(short) + " |")
    print("|---" * (2 + len(short)) + "|")
    for level in levels:
        mine = evaluate([best["options"]], seeds, args.workers, ids, level, feedback="observer")[0]
        expert = evaluate([{}], seeds, args.workers, ids, level, feedback="estimate")[0]
        print(f"| {level} | observer | {cells(mine)} |")
        print(f"| {level} | expert | {cells(expert)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
