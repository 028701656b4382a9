"""Acceptance of the torque-split expert on fpgym/PumaPolish-v0 (issue bounds), and the known behaviour of the
uncorrected variants as regression tests."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fpgym
from fpgym.wrappers import Scorecard

ID = "fpgym/PumaPolish-v0"
E1_PAPER_M = 3.2e-4  # [FZ] §6: e1 ≤ 3.2e-4 m in force/position mode
E2_PAPER_M = 2.1e-4  # [FZ] §6: e2 ≤ 2.1e-4 m in position-only mode


def _episode(variant: str = "ours", **kwargs) -> tuple[dict, list[float]]:
    env = Scorecard(gym.make(ID, **kwargs))
    expert = fpgym.make_expert(env, variant)
    obs, _ = env.reset(seed=0)
    forces = []
    while True:
        obs, _, terminated, truncated, info = env.step(expert(obs))
        if info["phase"] != "ramp":
            forces.append(info["force_n"])
        if terminated or truncated:
            return info["scorecard"], forces


@pytest.mark.parametrize(
    "kwargs",
    [dict(), dict(path="circle", force_n=50.0), dict(arm="puma560")],
    ids=["line-100N", "circle-50N", "puma560"],
)
def test_default_expert_meets_the_force_position_bounds(kwargs: dict) -> None:
    card, forces = _episode(**kwargs)
    target = kwargs.get("force_n", 100.0)
    assert not card["diverged"] and card["success"]
    assert card["pos_err_max_m"] <= E1_PAPER_M
    assert card["force_err_rms_n"] <= 3.0
    assert card["force_err_max_n"] <= 15.0
    assert abs(np.mean(forces) - target) <= 1.0
    assert card["contact_loss_s"] == 0.0 and min(forces) > 0.0


@pytest.mark.parametrize("kwargs", [dict(), dict(arm="puma560")], ids=["paper", "puma560"])
def test_default_expert_position_only(kwargs: dict) -> None:
    card, _ = _episode(contact=False, **kwargs)
    assert card["pos_err_free_max_m"] <= E2_PAPER_M and card["success"]


def test_lq_variant_pins_the_tool_and_barely_presses() -> None:
    """docs/torque_split.md, "Rigid contact": with LQ-consistent signs the current loop is neutral; in rigid contact the
    position loop holds the tool at the planned height and the force is not regulated."""
    card, forces = _episode("lq")
    assert card["pos_err_max_m"] < 1e-5
    assert np.mean(forces) < 10.0  # of 100 N
    assert card["contact_loss_s"] > 0.5


def test_paper_variant_presses_low() -> None:
    """(20) + (22) with the printed gains and signs: tracks the path like the paper (e1 within its bound), but
    the double compensation and the printed feedforward signs leave the force well below the target."""
    card, forces = _episode("paper")
    assert not card["diverged"]
    assert card["pos_err_max_m"] <= E1_PAPER_M
    assert -25.0 < card["force_mean_err_n"] < -5.0
    assert card["force_err_rms_n"] > 10.0


@pytest.mark.parametrize("robot", ["paper", "puma560"])
def test_insert_expert_plunges_and_presses_home(robot: str) -> None:
    """fpgym/PumaInsert-v0: position-controlled plunge (no wall contact), then the force loop presses the peg
    home with the desired 30 N; the wrist moment is regulated through the desired joint torques (no moment)."""
    env = Scorecard(gym.make("fpgym/PumaInsert-v0", arm=robot))
    expert = fpgym.make_expert(env)
    obs, _ = env.reset(seed=0)
    forces, phases = [], []
    while True:
        obs, _, terminated, truncated, info = env.step(expert(obs))
        forces.append(info["force_n"])
        phases.append(info["phase"])
        if terminated or truncated:
            break
    card = info["scorecard"]
    assert terminated and card["success"] and info["insert_depth_m"] >= 0.029
    before = [f for f, p in zip(forces, phases) if p != "press"]
    assert max(before) < 1.0  # slid in without touching the walls
    assert abs(np.mean(forces[-300:]) - 30.0) <= 1.0  # pressed home with the desired force
    assert card["torque_err_max_nm"] < 5.0
