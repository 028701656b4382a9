"""Deburring: the burr model, and the experts on both deburring envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fpgym
from fpgym.tasks.deburr import BurrParams, Burrs
from fpgym.wrappers import Scorecard


def test_burr_model() -> None:
    params = BurrParams()
    burrs = Burrs.draw(params, 0.2, np.random.default_rng(0))
    assert params.count[0] <= len(burrs.heights_m) <= params.count[1]
    assert (np.diff(burrs.centers_m) > 0.5 * (burrs.widths_m[1:] + burrs.widths_m[:-1])).all()  # no overlap
    i, s = 0, float(burrs.centers_m[0])
    h0 = burrs.heights_m[i]
    force = burrs.step(s, 0.1, 100.0, 0.001)
    assert force == pytest.approx(params.resistance * 100.0 * h0 / params.h_ref_m)
    assert burrs.heights_m[i] == pytest.approx(h0 - params.preston * 100.0 * 0.1 * 0.001)  # Preston's law
    assert burrs.step(0.0, 0.1, 100.0, 0.001) == 0.0  # off the burrs
    assert burrs.step(s, 0.1, 0.0, 0.001) == 0.0  # no contact, no cutting


@pytest.mark.parametrize("env_id", ["fpgym/PumaDeburr-v0", "fpgym/Irb140Deburr-v0"])
def test_expert_removes_the_burrs(env_id: str) -> None:
    env = Scorecard(gym.make(env_id))
    expert = fpgym.make_expert(env)
    obs, _ = env.reset(seed=1)
    initial = env.unwrapped.task.burrs.residual_max_m
    forces = []
    while True:
        obs, _, terminated, truncated, info = env.step(expert(obs))
        forces.append(info["process_force_n"])
        if terminated or truncated:
            break
    card = info["scorecard"]
    assert initial > 2e-4 and card["burr_residual_max_m"] <= 1e-4 and card["success"]
    assert max(forces) > 0.5  # the burrs did resist


def test_irb140_feed_slows_on_the_burrs() -> None:
    """The thesis' speed adaptation: the y integral of the resisting force lowers the feed on a burr."""
    env = gym.make("fpgym/Irb140Deburr-v0", burr_preston=0.0)  # burrs that stay: the effect is clear
    expert = fpgym.make_expert(env)
    obs, info = env.reset(seed=0)
    speeds_on, speeds_off = [], []
    prev = info["progress_m"]
    while True:
        obs, _, terminated, truncated, info = env.step(expert(obs))
        speed = (info["progress_m"] - prev) / env.unwrapped.control_dt
        prev = info["progress_m"]
        if expert.state.name == "TASK" and 0.02 < info["progress_m"] < 0.08:
            (speeds_on if info["process_force_n"] > 0 else speeds_off).append(speed)
        if terminated or truncated:
            break
    assert np.mean(speeds_on) < 0.8 * np.mean(speeds_off)
