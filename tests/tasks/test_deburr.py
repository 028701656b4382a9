"""Deburring: the burr model, and the experts on both deburring envs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fpgym
from fpgym.env import make_task
from fpgym.tasks.deburr import Burrs
from fpgym.wrappers import Scorecard


def test_burr_model() -> None:
    params = make_task("puma", "deburr").spec.burrs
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


def _irb140_feed(burr_resistance: float) -> list[tuple[bool, float, float, float]]:
    """Per step of an Irb140Deburr episode (seed 0, burrs that stay): (in TASK, progress [m], process force [N],
    feed speed [m/s])."""
    env = gym.make("fpgym/Irb140Deburr-v0", burr_preston=0.0, burr_resistance=burr_resistance)
    expert = fpgym.make_expert(env)
    obs, info = env.reset(seed=0)
    rows, prev = [], info["progress_m"]
    while True:
        obs, _, terminated, truncated, info = env.step(expert(obs))
        speed = (info["progress_m"] - prev) / env.unwrapped.control_dt
        prev = info["progress_m"]
        rows.append((expert.state.name == "TASK", info["progress_m"], info["process_force_n"], speed))
        if terminated or truncated:
            return rows


def test_irb140_feed_slows_on_the_burrs() -> None:
    """The thesis' speed adaptation: the y integral of the resisting force lowers the feed on a burr — against the
    same episode with burrs that resist with no force (paired step by step: the plan's own speed profile and the
    surface friction, which resists everywhere, cancel), and more so for a larger resistance."""
    free = _irb140_feed(0.0)
    ratios = []
    for resistance in (0.3, 0.6):
        rows = _irb140_feed(resistance)
        steps = [i for i, (task, s, force, _) in enumerate(rows[: len(free)]) if task and force > 0 and 0.02 < s < 0.08]
        assert len(steps) > 50
        ratios.append(np.mean([rows[i][3] for i in steps]) / np.mean([free[i][3] for i in steps]))
    assert ratios[0] < 0.985 and ratios[1] < ratios[0] - 0.01, ratios  # measured 0.971, 0.942
