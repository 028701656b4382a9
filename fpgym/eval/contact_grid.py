"""Contact quality per physics step: does the tool–workpiece contact flicker (drop for single physics steps
while the tool carries its load), and does the tool really lift?

Behind ``baselines/contact_grid.py`` (the full grid of paths × forces × friction × durations, a table for the
README) and ``tests/plant/test_plant.py`` (a coarse grid). It reads the contact force at every physics step from the
plant's sensor history (:meth:`fpgym.plant.base.ScenePlant.period_force_samples`).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

FLICKER_STEPS = 2
"""A contact drop of at most this many physics steps counts as flicker (a real lift lasts longer)."""


def drop_runs(in_contact: np.ndarray) -> list[int]:
    """Lengths of the runs of ``False`` between ``True`` samples (drops with contact before and after)."""
    runs, n, seen = [], 0, False
    for c in in_contact:
        if c:
            if seen and n:
                runs.append(n)
            seen, n = True, 0
        elif seen:
            n += 1
    return runs


def expert_steps(env_id: str, seed: int, policy: Any = None, **env_kwargs: Any) -> Iterator[tuple[Any, Any, dict]]:
    """Steps one episode (the env's expert unless ``policy`` is given: ``env → obs → action``) under the scorecard
    and yields ``(env.unwrapped, obs, info)`` after each step; the env is closed at the end."""
    import fpgym
    from fpgym.wrappers import Scorecard

    env = Scorecard(gym.make(env_id, **env_kwargs))
    act = fpgym.make_expert(env) if policy is None else policy(env)
    obs, _ = env.reset(seed=seed)
    try:
        while True:
            obs, _, terminated, truncated, info = env.step(act(obs))
            yield env.unwrapped, obs, info
            if terminated or truncated:
                return
    finally:
        env.close()


def episode_contact(
    env_id: str = "fpgym/PumaPolish-v0", policy: Any = None, seed: int = 0, **env_kwargs: Any
) -> dict[str, Any]:
    """One episode (the env's expert unless ``policy`` is given: ``env → obs → action``) with the contact
    recorded at every physics step of the scored steps that want contact (desired force > 0).

    Returns:
        ``flicker`` (drops of ≤ :data:`FLICKER_STEPS` physics steps), ``lifts`` (longer drops), ``lifted_s``
        (time in them), ``steps`` (physics steps examined), ``max_drop_steps``, the scorecard's
        ``force_err_rms_n`` and ``contact_loss_s``, and ``diverged``.
    """
    samples: list[np.ndarray] = []
    for base, _, info in expert_steps(env_id, seed, policy, **env_kwargs):
        if info["phase"] in base.task.scored_phases and info["force_d_n"] > 0.0:
            _, force = base.plant.period_force_samples()
            samples.append(force.any(axis=1))
    dt = float(base.model.opt.timestep)
    contact = np.concatenate(samples) if samples else np.zeros(0, dtype=bool)
    runs = drop_runs(contact)
    flicker = [r for r in runs if r <= FLICKER_STEPS]
    lifts = [r for r in runs if r > FLICKER_STEPS]
    card = info["scorecard"]
    return {
        "flicker": len(flicker),
        "lifts": len(lifts),
        "lifted_s": sum(lifts) * dt,
        "steps": int(contact.size),
        "max_drop_steps": max(runs, default=0),
        "force_err_rms_n": card["force_err_rms_n"],
        "contact_loss_s": card["contact_loss_s"],
        "diverged": bool(card["diverged"]),
    }


def grid(
    paths: Sequence[str],
    forces_n: Sequence[float],
    frictions: Sequence[float],
    durations_s: Sequence[float],
    env_id: str = "fpgym/PumaPolish-v0",
    **env_kwargs: Any,
) -> Iterable[dict[str, Any]]:
    """:func:`episode_contact` over every combination (yields one row per cell, with its settings)."""
    for path, force, friction, duration in itertools.product(paths, forces_n, frictions, durations_s):
        cell = dict(path=path, force_n=float(force), friction=float(friction), duration_s=float(duration))
        yield {**cell, **episode_contact(env_id, **cell, **env_kwargs)}


def markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The grid as a Markdown table."""
    lines = [
        "| path | F [N] | ζ | duration [s] | single-step drops | longest drop [steps] | lifts (> 2 steps) "
        "| lifted [s] | e3 RMS [N] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['path']} | {r['force_n']:g} | {r['friction']:g} | {r['duration_s']:g} | {r['flicker']} "
            f"| {r['max_drop_steps']} | {r['lifts']} | {r['lifted_s']:.4f} | {r['force_err_rms_n']:.2f} |"
        )
    return "\n".join(lines)


SPEED_BINS_MPS = (0.0, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, np.inf)
"""Sliding-speed bins of :func:`friction_along_path` [m/s]."""


def friction_along_path(
    env_id: str = "fpgym/PumaPolish-v0", seed: int = 0, tolerance: float = 0.05, **env_kwargs: Any
) -> list[dict[str, Any]]:
    """The friction the contact carried along an expert episode, binned by the tool's sliding speed.

    Per scored control period in contact: the tool's speed along the surface (TCP displacement over the period)
    and the period's mean contact force; the ratio ``|f_t| / (ζ·|f_n|)`` is 1 for Coulomb friction.

    Returns:
        One row per non-empty bin of :data:`SPEED_BINS_MPS`: ``low_mps``, ``high_mps``, ``periods``, the ratio's
        ``median`` and 5th percentile ``p5``, and ``within`` (the share of periods within ``tolerance`` of 1).
    """
    speeds, ratios = [], []
    before = None
    for base, _, info in expert_steps(env_id, seed, **env_kwargs):
        tcp = base.plant.tcp_position().copy()
        force, normal, steps = base.plant.period_force()
        if (
            before is not None
            and info["phase"] in base.task.scored_phases
            and steps == base.plant.period_samples
            and normal > 1e-3
        ):
            axis, move = base.plant.workpiece_frame()[1], tcp - before
            speeds.append(float(np.linalg.norm(move - axis * (move @ axis))) / base.interface.control_dt)
            tangential = float(np.linalg.norm(force - axis * (force @ axis)))
            ratios.append(tangential / (base.model.pair_friction[0, 0] * normal))
        before = tcp
    speeds_a, ratios_a = np.array(speeds), np.array(ratios)
    rows = []
    for low, high in zip(SPEED_BINS_MPS[:-1], SPEED_BINS_MPS[1:]):
        r = ratios_a[(speeds_a >= low) & (speeds_a < high)]
        if r.size:
            rows.append(
                {
                    "low_mps": low,
                    "high_mps": high,
                    "periods": int(r.size),
                    "median": float(np.median(r)),
                    "p5": float(np.percentile(r, 5)),
                    "within": float(np.mean(np.abs(r - 1) <= tolerance)),
                }
            )
    return rows


def drive_friction_mismatch(
    env_id: str = "fpgym/PumaPolish-v0", seed: int = 0, **env_kwargs: Any
) -> dict[str, np.ndarray]:
    """Per joint, over the scored steps of an expert episode on a PUMA id: the plant's drive friction at the period's
    last physics step (MuJoCo's friction-loss constraint force, or the smooth friction the plant applied) minus the
    torque-split controller's model of it, −ri·Mdf·tanh(ω_d / 0.1 rad/s) (joint side [N·m]).

    Returns:
        ``rms_nm`` and ``max_nm`` of that difference, ``max_speed`` (the largest motor speed [rad/s]) and
        ``slow_share`` (the share of steps with |ω| < 0.3 rad/s, where tanh and the friction loss part), 6 each.
    """
    import mujoco

    from fpgym.plant.puma import SMOOTH_COULOMB_SPEED

    diffs, speeds = [], []
    coulomb = None
    for base, obs, info in expert_steps(env_id, seed, **env_kwargs):
        if coulomb is None:  # the env's own, once
            data, layout = base.data, base.obs_layout
            coulomb = np.array([d.joint_coulomb for d in base.robot.drives])
        if info["phase"] in base.task.scored_phases:
            plant = data.qfrc_applied[: len(coulomb)].copy()  # the smooth drive friction, if the plant has it
            rows = data.efc_type[: data.nefc] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF
            plant[data.efc_id[: data.nefc][rows]] += data.efc_force[: data.nefc][rows]
            diffs.append(plant + coulomb * np.tanh(obs[layout["motor_speed_d"]] / SMOOTH_COULOMB_SPEED))
            speeds.append(np.abs(obs[layout["motor_speed"]]))
    diff, speed = np.array(diffs), np.array(speeds)
    return {
        "rms_nm": np.sqrt((diff**2).mean(axis=0)),
        "max_nm": np.abs(diff).max(axis=0),
        "max_speed": speed.max(axis=0),
        "slow_share": (speed < 0.3).mean(axis=0),
    }
