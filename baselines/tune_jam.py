"""Tune the jam supervisor of the IRB140 insertion (``jam-aware``) on the ``-v1`` ``train`` level, then validate it
on every level of both insertion ids beside the paper's law.

The supervisor (:mod:`fpgym.controllers.insertion`) has three numbers that decide what it does on a wedged peg: the
tilt search's step (how far each re-alignment rotates the peg), the lateral moment at and above which a stalled peg
counts as wedged, and the back-off's set point (−0.5 N lifts the peg, 0 N only unloads it). They are searched on
:data:`GRID` on ``fpgym/Irb140Insert-v1`` (``train``, the tuning seeds 50000–50005: neither the protocol's
evaluation nor its validation seeds). A candidate's score is its inserted fraction first; among the candidates
that insert as often as the best, the lowest ½·(time to insert / the first's + e3 RMS / the first's). The winner is
:data:`fpgym.controllers.insertion.JAM_CONFIG`'s.
The script then prints, on every level of ``fpgym/Irb140Insert-v1``, the winner beside the thesis' law
(``expert``) and the privileged reference, and on every level of ``fpgym/PumaInsert-v1`` the paper's law
(``expert``, ``expert-wrist``): inserted fraction, mean time to insert (over the inserted episodes), e3 RMS / max.

    python baselines/tune_jam.py               # ≈ 5 min on one core: the grid, the winner, every level
    python baselines/tune_jam.py --fresh 20    # the validation on 20 fresh seeds (FRESH_SEED...) instead: ≈ 15 min
    python baselines/tune_jam.py --quick       # 2 candidates, 1 seed, train only: a smoke test
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from fpgym.eval.tuning import TUNE_SEEDS

IRB140_ID, PUMA_ID = "fpgym/Irb140Insert-v1", "fpgym/PumaInsert-v1"
FRESH_SEED = 60_000
"""``--fresh N`` validates on the seeds ``FRESH_SEED`` … ``FRESH_SEED + N − 1``: none of the protocol's evaluation
(20000–) or validation (30000–) seeds, nor the tuning seeds (50000–50005), nor a training env's (≥ 10⁶)."""
GRID: tuple[tuple[float, float, float], ...] = (
    (1.0, 0.03, 0.5),
    (2.0, 0.03, 0.5),
    (1.0, 0.06, 0.5),
    (0.5, 0.03, 0.5),
    (1.0, 0.03, 0.0),
    (2.0, 0.03, 0.0),
    (2.0, 0.06, 0.0),
)
"""The searched (tilt step [deg], wedging moment [N·m], back-off set point −[N]): the first is the default
:class:`~fpgym.controllers.insertion.JamConfig` the supervisor was built with."""


def candidate(tilt_step_deg: float, moment_nm: float, backoff_n: float) -> dict[str, Any]:
    """``make_expert``'s options of the jam-aware policy at these settings (the others :class:`JamConfig`'s
    defaults)."""
    from fpgym.controllers.insertion import JamConfig

    jam = JamConfig(tilt_step_rad=math.radians(tilt_step_deg), moment_nm=moment_nm, backoff_n=backoff_n)
    return {"jam_aware": True, "jam": jam}


def score(result: dict[str, float], reference: dict[str, float]) -> float:
    """½·(time to insert / the reference's + e3 RMS / the reference's) (module docstring)."""
    return 0.5 * (result["time"] / reference["time"] + result["rms"] / reference["rms"])


def episode(env_id: str, seed: int, policy: str | dict[str, Any], level: str) -> dict[str, float]:
    """One episode of a registered policy (a name) or of ``make_expert(env, **options)`` (a dict): inserted
    (success), the time the peg first reached the seat [s] (nan: never), e3 RMS and max [N]."""
    import gymnasium as gym

    import fpgym
    from fpgym.policies.registry import make_policy, policy_env_kwargs
    from fpgym.wrappers.scorecard import Scorecard

    if isinstance(policy, str):
        env = Scorecard(gym.make(env_id, **policy_env_kwargs(policy, env_id, {"randomize": level})))
        act = make_policy(policy, env, seed)
    else:
        env = Scorecard(gym.make(env_id, randomize=level))
        act = fpgym.make_expert(env, **policy)
    task = env.unwrapped.task
    obs, _ = env.reset(seed=seed)
    seated_s = math.nan
    while True:
        obs, _, terminated, truncated, info = env.step(act(obs))
        if math.isnan(seated_s) and task.inserted(info["insert_depth_m"], info["lateral_offset_m"]):
            seated_s = float(info["time_s"])
        if terminated or truncated:
            break
    card = info["scorecard"]
    env.close()
    return {
        "success": float(card["success"]),
        "time": seated_s,
        "rms": float(card["force_err_rms_n"]),
        "max": float(card["force_err_max_n"]),
    }


def _job(args: tuple[int, str, int, Any, str]) -> tuple[int, dict[str, float]]:
    k, env_id, seed, policy, level = args
    return k, episode(env_id, seed, policy, level)


def evaluate(policies: Sequence[Any], env_id: str, seeds: Sequence[int], level: str, workers: int) -> list[dict]:
    """Per policy: the inserted fraction, the mean time to insert over the inserted episodes, e3 RMS and max."""
    jobs = [(k, env_id, s, p, level) for k, p in enumerate(policies) for s in seeds]
    rows: dict[int, list[dict[str, float]]] = {k: [] for k in range(len(policies))}
    if workers <= 1:
        for job in jobs:
            k, row = _job(job)
            rows[k].append(row)
    else:
        with ProcessPoolExecutor(workers) as pool:
            for k, row in pool.map(_job, jobs):
                rows[k].append(row)
    out = []
    for k in range(len(policies)):
        r = rows[k]
        times = [x["time"] for x in r if x["success"]]
        out.append(
            {
                "success": float(np.mean([x["success"] for x in r])),
                "time": float(np.mean(times)) if times else math.nan,
                "rms": float(np.mean([x["rms"] for x in r])),
                "max": float(np.mean([x["max"] for x in r])),
            }
        )
    return out


def cells(m: dict[str, float]) -> str:
    """A table row's cells: inserted fraction, time to insert [s], e3 RMS / max [N]."""
    return f"{m['success']:.2f} | {m['time']:.1f} | {m['rms']:.2f} / {m['max']:.2f}"


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    from fpgym.registration import levels_of

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--quick", action="store_true", help="2 candidates on 1 seed, train only (a smoke test)")
    parser.add_argument("--fresh", type=int, default=0, help="validate on this many fresh seeds (FRESH_SEED ...)")
    args = parser.parse_args(argv)
    grid, seeds = (GRID[:2], TUNE_SEEDS[:1]) if args.quick else (GRID, TUNE_SEEDS)
    checks = tuple(range(FRESH_SEED, FRESH_SEED + args.fresh)) if args.fresh > 0 else seeds
    results = evaluate([candidate(*g) for g in grid], IRB140_ID, seeds, "train", args.workers)
    print(f"jam supervisor on {IRB140_ID}, train level, {len(seeds)} tuning seeds")
    print(
        "| tilt step [deg] | wedging moment [N·m] | back-off [N] | inserted | time to insert [s] | e3 RMS / max [N] "
        "| score |"
    )
    print("|---|---|---|---|---|---|---|")
    for g, r in zip(grid, results):
        print(f"| {g[0]:g} | {g[1]:g} | {0.0 - g[2]:g} | {cells(r)} | {score(r, results[0]):.3f} |")
    top = max(r["success"] for r in results)
    k = min((i for i in range(len(grid)) if results[i]["success"] == top), key=lambda i: score(results[i], results[0]))
    best = grid[k]
    print("best:", {"tilt_step_deg": best[0], "moment_nm": best[1], "backoff_n": best[2]})
    levels = ("train",) if args.quick else levels_of(IRB140_ID)
    which = f"{len(checks)} fresh seeds from {FRESH_SEED}" if args.fresh > 0 else f"{len(checks)} tuning seeds"
    print(f"\nvalidation on every level ({which} per cell)")
    print("| id | level | policy | inserted | time to insert [s] | e3 RMS / max [N] |")
    print("|---|---|---|---|---|---|")
    for env_id, names in ((IRB140_ID, ("jam-aware", "expert", "privileged")), (PUMA_ID, ("expert", "expert-wrist"))):
        for level in levels:
            policies: list[Any] = [candidate(*best) if n == "jam-aware" else n for n in names]
            for name, r in zip(names, evaluate(policies, env_id, checks, level, args.workers)):
                label = (
                    f"jam-aware ({best[0]:g} deg, {best[1]:g} N·m, {0.0 - best[2]:g} N)"
                    if name == "jam-aware"
                    else name
                )
                print(f"| {env_id.split('/')[-1]} | {level} | {label} | {cells(r)} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
