"""The jam-aware insertion policy on the IRB140 (fpgym.experts.insertion): built by name and by option, the expert
itself while the peg does not wedge, and an insertion where the expert wedges."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import fpgym
from fpgym.controllers.insertion import JAM_CONFIG, JamConfig
from fpgym.eval.runner import make_policy, rollout
from fpgym.experts.insertion import JamAwarePolicy

ID = "fpgym/Irb140Insert-v1"


def test_the_name_and_the_options_reach_the_supervisor() -> None:
    env = gym.make(ID)
    named = make_policy("jam-aware", env, 0)
    assert isinstance(named, JamAwarePolicy) and named.config == JAM_CONFIG
    spiral = fpgym.make_expert(env, jam_aware=True, jam=JamConfig(search="spiral", tilt_step_rad=0.01))
    assert spiral.supervisor.config.search == "spiral" and spiral.supervisor.config.tilt_step_rad == 0.01
    assert not isinstance(fpgym.make_expert(env), JamAwarePolicy)
    named.env.reset(seed=0)
    named(np.zeros(env.observation_space.shape, dtype=np.float32))
    assert np.array_equal(named.signals(), named.expert.signals()) and len(named.signals()) == 22
    env.close()
    with pytest.raises(ValueError, match="for the insertion task"):
        fpgym.make_expert(gym.make("fpgym/Irb140Polish-v1"), jam_aware=True)


def test_without_a_jam_it_is_the_expert_bit_for_bit() -> None:
    """An untilted hole on its planned axis: the peg slides home, the supervisor never acts, and every action is
    the expert's."""
    kwargs = {"hole_tilt_range_deg": [0.0, 0.0], "hole_offset_range_m": 0.0}
    env, twin = gym.make(ID, **kwargs), gym.make(ID, **kwargs)
    jam, expert = fpgym.make_expert(env, jam_aware=True), fpgym.make_expert(twin)
    obs, _ = env.reset(seed=3)
    twin.reset(seed=3)
    for _ in range(400):
        a, b = jam(obs), expert(obs)
        assert np.array_equal(a, b)
        obs, _, terminated, truncated, info = env.step(a)
        twin.step(b)
        if terminated or truncated:
            break
    assert terminated and jam.jams == 0 and jam.supervisor.held_s == 0.0
    assert abs(info["insert_depth_m"] - 0.03) < 1e-3


@pytest.mark.slow  # two IRB140 episodes of up to 20 s
def test_where_the_expert_wedges_the_jam_aware_policy_inserts() -> None:
    """A ``train`` tuning seed (50005: the hole tilted 4.4°, a 2.8 kN/m fixture, friction × 1.5) on which the thesis'
    law stalls 13 mm deep with −0.18 N·m about y; the supervisor backs off, tilts the peg and seats it."""
    expert, _ = rollout(ID, "expert", 50005, {"randomize": "train"})
    jam, _ = rollout(ID, "jam-aware", 50005, {"randomize": "train"})
    assert not expert["success"] and expert["insert_depth_m"] < 0.02, expert
    assert jam["success"] and math.isclose(jam["insert_depth_m"], 0.03, abs_tol=1e-3), jam
