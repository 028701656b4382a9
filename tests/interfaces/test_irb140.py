"""Acceptance of the IRB140 position-based force expert on fpgym/Irb140Polish-v0 (the thesis' force experiment)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fpgym
from fpgym.controllers.position_force import ContactState
from fpgym.wrappers import Scorecard

ID = "fpgym/Irb140Polish-v0"


def _episode(seed: int, **kwargs) -> tuple[dict, list[dict], object, list[np.ndarray]]:
    env = Scorecard(gym.make(ID, **kwargs))
    expert = fpgym.make_expert(env)
    obs, _ = env.reset(seed=seed)
    infos, targets = [], []
    while True:
        obs, _, terminated, truncated, info = env.step(expert(obs))
        infos.append({**info, "fsm_state": expert.state.name})  # the expert publishes its machine's state
        targets.append(obs[0:6].copy())
        if terminated or truncated:
            return info["scorecard"], infos, expert, targets


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fsm_order_and_task_force(seed: int) -> None:
    card, infos, expert, _ = _episode(seed)
    order = [state for _, state in expert.fsm.history]
    assert order == [ContactState.APPROACH, ContactState.FORCE_STAB, ContactState.TASK, ContactState.STOP]
    reported = [i["fsm_state"] for i in infos]
    ranks = [ContactState[s] for s in reported]
    assert all(a <= b for a, b in zip(ranks, ranks[1:]))  # never back
    assert card["success"] and not card["diverged"]
    assert card["force_err_rms_n"] <= 0.3  # with the default sensor noise
    assert card["contact_loss_s"] == 0.0
    assert infos[-1]["progress_m"] >= 0.097


def test_impact_peak_does_not_move_the_pose_during_the_wait() -> None:
    _, infos, expert, targets = _episode(0)
    t_contact = next(t for t, s in expert.fsm.history if s is ContactState.FORCE_STAB)
    t1 = expert.fsm.t1
    held = [q for q, i in zip(targets, infos) if t_contact + 0.035 <= i["time_s"] <= t_contact + t1 - 0.005]
    assert len(held) >= 5
    assert np.abs(np.array(held) - held[0]).max() < 1e-9  # the same target throughout the wait


def test_surface_height_is_unknown_and_drawn_per_seed() -> None:
    env = gym.make(ID)
    offsets = {round(env.reset(seed=s)[1]["randomization"]["surface_offset_m"], 6) for s in range(5)}
    assert len(offsets) == 5 and all(abs(o) <= 0.01 for o in offsets)


def _insert(seed: int, expert_options: dict | None = None) -> tuple[dict, list[dict]]:
    env = Scorecard(gym.make("fpgym/Irb140Insert-v0"))
    expert = fpgym.make_expert(env, **(expert_options or {}))
    obs, reset_info = env.reset(seed=seed)
    infos = []
    while True:
        obs, _, terminated, truncated, info = env.step(expert(obs))
        infos.append(info)
        if terminated or truncated:
            return {**info, "draws": reset_info["randomization"]}, infos


@pytest.mark.slow  # ten whole episodes
def test_insert_expert_succeeds_on_nine_of_ten_seeds() -> None:
    results = [_insert(seed)[0] for seed in range(10)]
    assert sum(bool(r["scorecard"]["success"]) for r in results) >= 9
    assert all(r["insert_depth_m"] > 0 for r in results)
    assert results[0]["scorecard"]["insert_depth_m"] == results[0]["insert_depth_m"]


@pytest.mark.slow
def test_insertion_needs_the_moment_law() -> None:
    """The hole's tilt (3°–5° either way, unknown) is one the peg cannot enter without accommodating: over 10
    seeds the thesis' controller succeeds on ≥ 90 % with the moment law and on ≤ 50 % without it, and the contact
    threshold is crossed in every episode (the state machine leaves APPROACH) — with and without. (Measured over
    seeds 0–19: 20/20 with the law, 1/20 without; the test runs seeds 0–9.)"""
    from fpgym.controllers.position_force import MomentLaw

    def run(seed: int, law: bool) -> tuple[bool, bool]:
        env = Scorecard(gym.make("fpgym/Irb140Insert-v0"))
        options = {} if law else {"moment_law": MomentLaw(kp=0.0, ki=0.0, dt=env.unwrapped.control_dt)}
        expert = fpgym.make_expert(env, **options)
        obs, _ = env.reset(seed=seed)
        crossed = False
        while True:
            obs, _, terminated, truncated, info = env.step(expert(obs))
            crossed |= expert.state is not ContactState.APPROACH
            if terminated or truncated:
                return bool(info["scorecard"]["success"]), crossed

    with_law = [run(seed, True) for seed in range(10)]
    without = [run(seed, False) for seed in range(10)]
    assert all(crossed for _, crossed in with_law + without)
    assert sum(ok for ok, _ in with_law) >= 9 and sum(ok for ok, _ in without) <= 5


def test_moment_accommodation_lowers_the_moment() -> None:
    """On a strongly tilted hole (seed 0: −3.7°) the moment law turns the peg: the largest moment about y_e is
    several times smaller than with the moment law switched off."""
    from fpgym.controllers.position_force import MomentLaw

    last, with_law = _insert(0)
    assert abs(last["draws"]["hole_tilt_deg"]) > 3.0
    _, without = _insert(0, dict(moment_law=MomentLaw(kp=0.0, ki=0.0, dt=0.03)))
    peak = lambda infos: max(abs(i["moment_err_nm"]) for i in infos)  # noqa: E731
    assert peak(with_law) < 0.5 * peak(without)
