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
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

PUMA_IDS = ("fpgym/PumaPolish-v0", "fpgym/PumaDeburr-v0", "fpgym/PumaInsert-v0")
TUNE_SEEDS: tuple[int, ...] = tuple(range(50_000, 50_006))
"""The tuning episodes' seeds (``train`` level): not the protocol's evaluation seeds, not its validation seeds."""
PLAIN: dict[str, float] = {
    "force_ki": 20.0,
    "force_kp": 0.0,
    "contact_gate_n": -math.inf,
    "force_integral_max_ns": math.inf,
}
"""The straightforward integral loop on the wrist reading: the sensorless expert's gain, no gating, no limit."""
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


def episode(env_id: str, seed: int, options: dict[str, float], level: str = "train") -> dict[str, float]:
    """One episode of the wrist-loop expert with ``options``; its e3 RMS, e3 max [N] and success."""
    import gymnasium as gym

    import fpgym
    from fpgym.wrappers.scorecard import Scorecard

    env = Scorecard(gym.make(env_id, wrist_sensor=True, randomize=level))
    policy = fpgym.make_expert(env, force_feedback="wrist", **options)
    obs, _ = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            break
    card = info["scorecard"]
    env.close()
    return {
        "rms": float(card["force_err_rms_n"]),
        "max": float(card["force_err_max_n"]),
        "success": float(card["success"]),
    }


def _job(args: tuple[int, str, int, dict[str, float]]) -> tuple[int, str, dict[str, float]]:
    k, env_id, seed, options = args
    return k, env_id, episode(env_id, seed, options)


def evaluate(candidates: list[dict[str, float]], seeds: tuple[int, ...], workers: int) -> list[dict[str, Any]]:
    """Per candidate and id: the mean e3 RMS, e3 max and success over ``seeds``."""
    jobs = [(k, env_id, seed, c) for k, c in enumerate(candidates) for env_id in PUMA_IDS for seed in seeds]
    acc: dict[tuple[int, str], list[dict[str, float]]] = {}
    with ProcessPoolExecutor(workers) as pool:
        for k, env_id, row in pool.map(_job, jobs, chunksize=4):
            acc.setdefault((k, env_id), []).append(row)
    out = []
    for k, c in enumerate(candidates):
        per_id = {
            env_id: {m: float(np.mean([r[m] for r in acc[(k, env_id)]])) for m in ("rms", "max", "success")}
            for env_id in PUMA_IDS
        }
        out.append({"options": c, "ids": per_id})
    return out


def score(result: dict[str, Any], plain: dict[str, Any]) -> float:
    """½·(RMS/RMS_plain + max/max_plain) averaged over the ids; inf where it is worse than plain's on an id in
    e3 RMS, e3 max or success."""
    total = 0.0
    for env_id, m in result["ids"].items():
        p = plain["ids"][env_id]
        if m["success"] < p["success"] or m["rms"] > p["rms"] or m["max"] > p["max"]:
            return math.inf
        total += 0.5 * (m["rms"] / p["rms"] + m["max"] / p["max"])
    return total / len(result["ids"])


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
    results = evaluate([PLAIN, *candidates], seeds, args.workers)
    plain, rest = results[0], results[1:]
    short = [i.split("/")[-1].removesuffix("-v0") for i in PUMA_IDS]
    print(f"wrist force loop, train level, {len(seeds)} seeds per id; cells: e3 RMS / e3 max [N], success")
    print("| ki [1/s] | kp | gate [N] | ∫max [N·s] | " + " | ".join(short) + " | score |")
    print("|---" * (5 + len(short)) + "|")
    for r in [plain, *sorted(rest, key=lambda r: score(r, plain))]:
        o = r["options"]
        cells = " | ".join(f"{m['rms']:.2f} / {m['max']:.1f}, {m['success']:.2f}" for m in r["ids"].values())
        label = " (plain)" if r is plain else ""
        print(
            f"| {o['force_ki']:g}{label} | {o['force_kp']:g} | {o['contact_gate_n']:g} | "
            f"{o['force_integral_max_ns']:g} | {cells} | {score(r, plain):.3f} |"
        )
    best = min(rest, key=lambda r: score(r, plain))
    print("best:", {k: v for k, v in best["options"].items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
