"""The range each expert is meant for, and the check that it holds there: no contact lost and the force-error RMS
within 10 % of the target (and success) on every cell.

* **Torque-split expert** (the PUMA ids): lines and circles, 30–150 N, dry friction ζ 0.05–0.3, out-and-back
  durations 4–12 s (:data:`PUMA_RANGE`), on the nominal plant.
* **Position-based force expert** (the IRB140 ids): the corners of the ``train`` randomisation level —
  workpiece/fixture stiffness and friction at both ends of their training intervals, the sensor's noise and bias
  at the high end (:func:`irb140_corners`). The ``test`` level reaches beyond it on purpose (stiffer workpieces,
  noisier sensors): that is where a learned correction has room, and a privileged controller shows that success
  stays reachable there (``fpgym.experts``, ``privileged=True``).

Behind ``baselines/expert_range.py`` (the full grids, tables for the README) and ``tests/eval/test_expert_range.py``
(coarse grids).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym

from fpgym.eval.contact_grid import grid
from fpgym.randomization import IRB140_RANGES

PUMA_RANGE: dict[str, tuple[Any, ...]] = {
    "paths": ("line", "circle"),
    "forces_n": (30.0, 60.0, 100.0, 150.0),
    "frictions": (0.05, 0.12, 0.3),
    "durations_s": (4.0, 8.0, 12.0),
}
"""The torque-split expert's documented range (the full grid of ``baselines/expert_range.py``)."""
FORCE_RMS_FRACTION = 0.1


def holds(row: dict[str, Any]) -> bool:
    """A cell holds: no lift-off and the force-error RMS within 10 % of the target force."""
    return (
        row["lifts"] == 0
        and row["contact_loss_s"] == 0.0
        and row["force_err_rms_n"] <= FORCE_RMS_FRACTION * row["force_n"]
    )


def puma_grid(
    paths: Sequence[str] = PUMA_RANGE["paths"],
    forces_n: Sequence[float] = PUMA_RANGE["forces_n"],
    frictions: Sequence[float] = PUMA_RANGE["frictions"],
    durations_s: Sequence[float] = PUMA_RANGE["durations_s"],
    **env_kwargs: Any,
) -> Iterable[dict[str, Any]]:
    """The torque-split expert on ``fpgym/PumaPolish-v0`` over a grid (default: :data:`PUMA_RANGE`); each row also
    says whether it ``holds``."""
    for row in grid(paths, forces_n, frictions, durations_s, **env_kwargs):
        yield {**row, "holds": holds(row)}


def irb140_corners() -> list[dict[str, float]]:
    """The corners of the IRB140's ``train`` level: stiffness × friction at both ends, noise and bias high."""
    r = IRB140_RANGES
    return [
        {
            "stiffness_scale": k,
            "friction_scale": f,
            "sensor_noise_scale": r["sensor_noise_scale"].train[1],
            "sensor_bias_scale": r["sensor_bias_scale"].train[1],
        }
        for k, f in itertools.product(r["stiffness_scale"].train, r["friction_scale"].train)
    ]


def irb140_episode(env_id: str, draws: dict[str, float], seed: int, policy: str = "expert") -> dict[str, Any]:
    """One episode of the IRB140 expert (or ``"privileged"``) with the plant's factors fixed to ``draws`` (the task's
    own draws — surface height, hole pose — come from the seed)."""
    import fpgym
    from fpgym.wrappers import Scorecard

    env = Scorecard(gym.make(env_id))
    base = env.unwrapped
    base.interface.randomize = lambda level, rng: (base.interface.apply_randomization(draws), dict(draws))[1]
    act = fpgym.make_expert(env, privileged=policy == "privileged")
    obs, _ = env.reset(seed=seed)
    while True:
        obs, _, terminated, truncated, info = env.step(act(obs))
        if terminated or truncated:
            break
    env.close()
    card = info["scorecard"]
    force = base.task.force_n
    ok = bool(card["success"]) and card["contact_loss_s"] == 0.0
    return {
        "env": env_id,
        "seed": seed,
        **draws,
        "success": bool(card["success"]),
        "force_err_rms_n": card["force_err_rms_n"],
        "contact_loss_s": card["contact_loss_s"],
        "holds": ok and (base.task.mode == "insertion" or card["force_err_rms_n"] <= FORCE_RMS_FRACTION * force),
    }


def irb140_grid(env_ids: Sequence[str], seeds: Sequence[int] = (0, 1, 2)) -> Iterable[dict[str, Any]]:
    """:func:`irb140_episode` on every corner × seed of every id."""
    for env_id in env_ids:
        for draws in irb140_corners():
            for seed in seeds:
                yield irb140_episode(env_id, draws, seed)


def markdown_irb140(rows: Sequence[dict[str, Any]]) -> str:
    """The IRB140 corners as a Markdown table (per id and corner: success, worst e3 RMS)."""
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["env"], r["stiffness_scale"], r["friction_scale"]), []).append(r)
    lines = [
        "| id | stiffness × | friction × | noise, bias × | success | e3 RMS worst [N] | holds |",
        "|---|---|---|---|---|---|---|",
    ]
    for (env_id, k, f), group in groups.items():
        worst = max(g["force_err_rms_n"] for g in group)
        lines.append(
            f"| {env_id.removeprefix('fpgym/')} | {k:g} | {f:g} | {group[0]['sensor_noise_scale']:g} "
            f"| {sum(g['success'] for g in group)}/{len(group)} | {worst:.3f} "
            f"| {'yes' if all(g['holds'] for g in group) else 'no'} |"
        )
    return "\n".join(lines)
